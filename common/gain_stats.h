// The running mean of a policy's gains and its 95 % confidence interval.
//
// Every method reports, for each policy it ran, W (the mean gain of the
// trials that used it, equation 5 of the paper), how many trials that mean
// is over, and a 95 % interval for it. The interval is Student's t interval
// on the sample standard deviation, clamped to [0, 1]: a trial's gain is
// gamma^h for the step h that entered a goal, or 0, so it lies in [0, 1],
// and so does every true mean. With fewer than two trials nothing is known
// and the interval is all of [0, 1].
//
// Thread safety: a plain value type; no shared state.
#ifndef POLICY_REUSE_COMMON_GAIN_STATS_H_
#define POLICY_REUSE_COMMON_GAIN_STATS_H_

namespace policy_reuse {

// The two-sided 95 % quantile of Student's t with `dof` degrees of freedom
// (t_{0.975, dof}): the exact table value for dof 1..30, a Cornish-Fisher
// expansion beyond (error below 1e-4), 1.959964 for dof of a million or
// more. `dof` must be at least 1.
double StudentT975(int dof);

struct Interval {
  double low = 0;
  double high = 1;
};

// Sums kept exactly as they arrive, so two runs that see the same gains in
// the same order report bit-identical numbers.
class GainStats {
 public:
  void Add(double gain) {
    ++count_;
    sum_ += gain;
    sum_squares_ += gain * gain;
  }

  // Sums as count(), sum() and sum_squares() gave them (e.g. stored in a
  // checkpoint): the result reports bit-identical numbers.
  static GainStats FromSums(int count, double sum, double sum_squares) {
    GainStats s;
    s.count_ = count;
    s.sum_ = sum;
    s.sum_squares_ = sum_squares;
    return s;
  }

  int count() const { return count_; }
  double sum() const { return sum_; }
  double sum_squares() const { return sum_squares_; }
  // W: the mean gain, 0 with no trial.
  double mean() const { return count_ > 0 ? sum_ / count_ : 0.0; }
  // The sample standard deviation (n - 1), 0 with fewer than two trials.
  double stddev() const;
  Interval Interval95() const;

 private:
  int count_ = 0;
  double sum_ = 0;
  double sum_squares_ = 0;
};

}  // namespace policy_reuse

#endif  // POLICY_REUSE_COMMON_GAIN_STATS_H_
