// A fresh temporary directory for a test or a benchmark, removed with
// everything in it when the object goes.
#ifndef POLICY_REUSE_TESTS_SUPPORT_TEMP_DIR_H_
#define POLICY_REUSE_TESTS_SUPPORT_TEMP_DIR_H_

#include <string>

namespace policy_reuse::testing {

class TempDir {
 public:
  // Under $TMPDIR (or /tmp); aborts when none can be made.
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace policy_reuse::testing

#endif  // POLICY_REUSE_TESTS_SUPPORT_TEMP_DIR_H_
