#include "common/exploration.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"

namespace policy_reuse {

double Schedule::At(int trial) const { return std::clamp(start + step * trial, min, max); }

absl::string_view StrategyKindName(StrategyKind kind) {
  switch (kind) {
    case StrategyKind::kRandom:
      return "random";
    case StrategyKind::kGreedy:
      return "greedy";
    case StrategyKind::kEpsilonGreedy:
      return "epsilon-greedy";
    case StrategyKind::kBoltzmann:
      return "boltzmann";
    case StrategyKind::kPiReuse:
      return "pi-reuse";
  }
  return "unknown";
}

absl::StatusOr<StrategyKind> ParseStrategyKind(absl::string_view name) {
  for (StrategyKind k : {StrategyKind::kRandom, StrategyKind::kGreedy, StrategyKind::kEpsilonGreedy,
                         StrategyKind::kBoltzmann, StrategyKind::kPiReuse}) {
    if (StrategyKindName(k) == name) return k;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown strategy '", name,
                   "'; expected random, greedy, epsilon-greedy, boltzmann or pi-reuse"));
}

StrategySpec PaperStrategy(StrategyKind kind) {
  StrategySpec spec;
  spec.kind = kind;
  return spec;
}

std::string DescribeStrategy(const StrategySpec& spec) {
  switch (spec.kind) {
    case StrategyKind::kEpsilonGreedy:
      return absl::StrCat("epsilon-greedy(", spec.epsilon.start, "+", spec.epsilon.step, "/trial)");
    case StrategyKind::kBoltzmann:
      return absl::StrCat("boltzmann(", spec.tau.start, "+", spec.tau.step, "/trial)");
    case StrategyKind::kPiReuse:
      return absl::StrCat("pi-reuse(psi=", spec.psi, ", upsilon=", spec.upsilon, ")");
    default:
      return std::string(StrategyKindName(spec.kind));
  }
}

PiReuseProbabilities PiReuseProbabilitiesAt(double psi, double upsilon, int h) {
  const double psi_h = psi * std::pow(upsilon, h - 1);
  // With probability 1 - psi_h the learner runs epsilon-greedy on the new
  // policy with greedy probability epsilon = 1 - psi_h.
  return {psi_h, (1 - psi_h) * (1 - psi_h), (1 - psi_h) * psi_h};
}

namespace {

Action RandomAction(Rng& rng) { return static_cast<Action>(UniformIndex(rng, kNumActions)); }

class RandomExplorer final : public Explorer {
 public:
  void BeginTrial(int) override {}
  Action Choose(const QTable&, int, Rng& rng) override { return RandomAction(rng); }
};

class GreedyExplorer final : public Explorer {
 public:
  void BeginTrial(int) override {}
  Action Choose(const QTable& q, int state, Rng& rng) override {
    return q.GreedyAction(state, rng);
  }
};

class EpsilonGreedyExplorer final : public Explorer {
 public:
  explicit EpsilonGreedyExplorer(Schedule epsilon) : schedule_(epsilon) {}
  void BeginTrial(int trial) override { greedy_probability_ = schedule_.At(trial); }
  Action Choose(const QTable& q, int state, Rng& rng) override {
    return Bernoulli(rng, greedy_probability_) ? q.GreedyAction(state, rng) : RandomAction(rng);
  }

 private:
  Schedule schedule_;
  double greedy_probability_ = 0;
};

class BoltzmannExplorer final : public Explorer {
 public:
  explicit BoltzmannExplorer(Schedule tau) : schedule_(tau) {}
  void BeginTrial(int trial) override { tau_ = schedule_.At(trial); }
  Action Choose(const QTable& q, int state, Rng& rng) override {
    // Shift by the maximum so that exp never overflows, whatever tau is.
    if (tau_ == 0) return RandomAction(rng);  // exp(0) everywhere: uniform.
    const double best = q.MaxValue(state);
    double weights[kNumActions];
    double total = 0;
    for (int a = 0; a < kNumActions; ++a) {
      const double advantage = q.at(state, a) - best;
      weights[a] = advantage == 0 ? 1.0 : std::exp(tau_ * advantage);
      total += weights[a];
    }
    double u = UniformUnit(rng) * total;
    for (int a = 0; a < kNumActions - 1; ++a) {
      if (u < weights[a]) return static_cast<Action>(a);
      u -= weights[a];
    }
    return static_cast<Action>(kNumActions - 1);
  }

 private:
  Schedule schedule_;
  double tau_ = 0;
};

// Table 1 of the paper.
class PiReuseExplorer final : public Explorer {
 public:
  PiReuseExplorer(const QTable& past, double psi, double upsilon)
      : psi_(psi), upsilon_(upsilon), past_greedy_(past.num_states()) {
    // The past policy is fixed, so its argmax sets are computed once.
    for (int s = 0; s < past.num_states(); ++s) past_greedy_[s] = past.GreedyMask(s);
  }
  void BeginTrial(int) override { psi_h_ = psi_; }
  Action Choose(const QTable& q, int state, Rng& rng) override {
    const double psi_h = psi_h_;
    psi_h_ *= upsilon_;
    if (Bernoulli(rng, psi_h)) return ActionFromMask(past_greedy_[state], rng);
    return Bernoulli(rng, 1.0 - psi_h) ? q.GreedyAction(state, rng) : RandomAction(rng);
  }

 private:
  double psi_;
  double upsilon_;
  double psi_h_ = 0;
  std::vector<uint8_t> past_greedy_;
};

absl::Status CheckSchedule(absl::string_view name, const Schedule& s) {
  if (!std::isfinite(s.start) || !std::isfinite(s.step) || std::isnan(s.min) || std::isnan(s.max) ||
      s.min > s.max) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, " schedule must have finite start and step and min <= max"));
  }
  return absl::OkStatus();
}

absl::Status CheckProbability(absl::string_view name, double p) {
  if (!(p >= 0.0 && p <= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(name, " is ", p, "; it must be in [0, 1]"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<Explorer>> MakeExplorer(const StrategySpec& spec, const QTable* past,
                                                       int num_states) {
  switch (spec.kind) {
    case StrategyKind::kRandom:
      return std::make_unique<RandomExplorer>();
    case StrategyKind::kGreedy:
      return std::make_unique<GreedyExplorer>();
    case StrategyKind::kEpsilonGreedy: {
      if (auto s = CheckSchedule("epsilon", spec.epsilon); !s.ok()) return s;
      if (spec.epsilon.min < 0 || spec.epsilon.max > 1) {
        return absl::InvalidArgumentError("epsilon schedule must be clamped within [0, 1]");
      }
      return std::make_unique<EpsilonGreedyExplorer>(spec.epsilon);
    }
    case StrategyKind::kBoltzmann: {
      if (auto s = CheckSchedule("tau", spec.tau); !s.ok()) return s;
      return std::make_unique<BoltzmannExplorer>(spec.tau);
    }
    case StrategyKind::kPiReuse: {
      if (auto s = CheckProbability("psi", spec.psi); !s.ok()) return s;
      if (auto s = CheckProbability("upsilon", spec.upsilon); !s.ok()) return s;
      if (past == nullptr) {
        return absl::InvalidArgumentError("pi-reuse needs a past policy");
      }
      if (past->num_states() != num_states) {
        return absl::InvalidArgumentError(absl::StrCat("past policy has ", past->num_states(),
                                                       " states but the domain has ", num_states));
      }
      return std::make_unique<PiReuseExplorer>(*past, spec.psi, spec.upsilon);
    }
  }
  return absl::InvalidArgumentError("unknown strategy kind");
}

}  // namespace policy_reuse
