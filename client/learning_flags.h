// The learning parameters that submit-task and similarity submit share.
#ifndef POLICY_REUSE_CLIENT_LEARNING_FLAGS_H_
#define POLICY_REUSE_CLIENT_LEARNING_FLAGS_H_

#include <CLI/CLI.hpp>
#include <cstdint>

#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

// H, psi, upsilon, alpha, gamma and the seed. Each is a wrapper message in
// JobSpec, set only when its flag was given so that the server's default
// applies otherwise; that is why each is paired with the CLI11 option that
// tells whether it was.
struct LearningFlags {
  int horizon = 0;
  double psi = 0;
  double upsilon = 0;
  double alpha = 0;
  double gamma = 0;
  uint64_t seed = 0;

  CLI::Option* horizon_opt = nullptr;
  CLI::Option* psi_opt = nullptr;
  CLI::Option* upsilon_opt = nullptr;
  CLI::Option* alpha_opt = nullptr;
  CLI::Option* gamma_opt = nullptr;
  CLI::Option* seed_opt = nullptr;

  void Register(CLI::App& command) {
    horizon_opt = command.add_option("--horizon", horizon, "H, steps per trial (default 100)");
    psi_opt = command.add_option("--psi", psi, "pi-reuse psi in [0,1] (default 1)");
    upsilon_opt =
        command.add_option("--upsilon", upsilon, "pi-reuse decay of psi in [0,1] (default 0.95)");
    alpha_opt = command.add_option("--alpha", alpha, "Learning rate in (0,1] (default 0.05)");
    gamma_opt = command.add_option("--gamma", gamma, "Discount in [0,1] (default 0.95)");
    seed_opt = command.add_option("--seed", seed, "Random seed (default: the server picks one)");
  }

  // Sets the fields whose flags were given.
  void ApplyTo(policyreuse::v1::JobSpec& spec) const {
    if (*horizon_opt) spec.mutable_horizon()->set_value(horizon);
    if (*psi_opt) spec.mutable_psi()->set_value(psi);
    if (*upsilon_opt) spec.mutable_upsilon()->set_value(upsilon);
    if (*alpha_opt) spec.mutable_alpha()->set_value(alpha);
    if (*gamma_opt) spec.mutable_gamma()->set_value(gamma);
    if (*seed_opt) spec.mutable_seed()->set_value(seed);
  }
};

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_LEARNING_FLAGS_H_
