// Tells ThreadSanitizer about absl::Mutex, for TSan builds only
// (deploy/sanitize.sh tsan links it into every executable).
//
// Why: Debian's libabsl_synchronization is not built with TSan, and
// absl::Mutex synchronizes through atomics and futexes inside that library,
// which TSan never sees. Without this, every access to a member guarded by
// an absl::Mutex in our code would be reported as a race. So the executable
// defines the Mutex and CondVar entry points itself: each forwards to the
// real one in the shared library (dlsym RTLD_NEXT) and adds the
// happens-before edges a mutex gives: acquire after locking, release before
// unlocking, and both around the waits that unlock inside.
//
// Memory accesses are ignored while the real function runs. Conditions
// (absl::Condition) are evaluated inside it, at times TSan cannot relate to
// the edges above (another thread's Unlock may evaluate ours), which would
// show as false races on the state they read; that state is written under
// the mutex anyway, so nothing real is hidden.
//
// The executable's definitions also interpose the calls that libgrpc makes
// to absl::Mutex (its grpc_core::Mutex wraps it), so gRPC's locks become
// visible to TSan too.
#include <dlfcn.h>
#include <sanitizer/tsan_interface.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "absl/base/options.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

static_assert(ABSL_OPTION_USE_INLINE_NAMESPACE == 1, "written for Debian's inline namespace");

extern "C" {
void AnnotateIgnoreReadsBegin(const char* file, int line);
void AnnotateIgnoreReadsEnd(const char* file, int line);
void AnnotateIgnoreWritesBegin(const char* file, int line);
void AnnotateIgnoreWritesEnd(const char* file, int line);
}

namespace {

#define PR_STR2(x) #x
#define PR_STR(x) PR_STR2(x)

// The real function `suffix` of class absl::<inline namespace>::`cls`,
// e.g. Real<void (*)(void*)>("5Mutex", "4LockEv").
template <typename F>
F Real(const char* cls, const char* suffix) {
  const char* ns = PR_STR(ABSL_OPTION_INLINE_NAMESPACE_NAME);
  const std::string name =
      std::string("_ZN4absl") + std::to_string(std::strlen(ns)) + ns + cls + suffix;
  void* f = dlsym(RTLD_NEXT, name.c_str());
  if (f == nullptr) {
    std::fprintf(stderr, "tsan_absl_mutex: %s not found\n", name.c_str());
    std::abort();
  }
  return reinterpret_cast<F>(f);
}

// Ignores memory accesses for its scope (see the file comment).
struct Ignore {
  Ignore() {
    AnnotateIgnoreReadsBegin(__FILE__, __LINE__);
    AnnotateIgnoreWritesBegin(__FILE__, __LINE__);
  }
  ~Ignore() {
    AnnotateIgnoreWritesEnd(__FILE__, __LINE__);
    AnnotateIgnoreReadsEnd(__FILE__, __LINE__);
  }
};

}  // namespace

#define PR_REAL(type, cls, suffix) static const auto real = Real<type>(cls, suffix)

namespace absl {
ABSL_NAMESPACE_BEGIN

using Cond = const Condition&;

void Mutex::Lock() {
  PR_REAL(void (*)(Mutex*), "5Mutex", "4LockEv");
  {
    Ignore ignore;
    real(this);
  }
  __tsan_acquire(this);
}

void Mutex::ReaderLock() {
  PR_REAL(void (*)(Mutex*), "5Mutex", "10ReaderLockEv");
  {
    Ignore ignore;
    real(this);
  }
  __tsan_acquire(this);
}

bool Mutex::TryLock() {
  PR_REAL(bool (*)(Mutex*), "5Mutex", "7TryLockEv");
  bool locked;
  {
    Ignore ignore;
    locked = real(this);
  }
  if (locked) __tsan_acquire(this);
  return locked;
}

bool Mutex::ReaderTryLock() {
  PR_REAL(bool (*)(Mutex*), "5Mutex", "13ReaderTryLockEv");
  bool locked;
  {
    Ignore ignore;
    locked = real(this);
  }
  if (locked) __tsan_acquire(this);
  return locked;
}

void Mutex::Unlock() {
  PR_REAL(void (*)(Mutex*), "5Mutex", "6UnlockEv");
  __tsan_release(this);
  Ignore ignore;
  real(this);
}

void Mutex::ReaderUnlock() {
  PR_REAL(void (*)(Mutex*), "5Mutex", "12ReaderUnlockEv");
  __tsan_release(this);
  Ignore ignore;
  real(this);
}

void Mutex::Await(Cond cond) {
  PR_REAL(void (*)(Mutex*, Cond), "5Mutex", "5AwaitERKNS0_9ConditionE");
  __tsan_release(this);
  {
    Ignore ignore;
    real(this, cond);
  }
  __tsan_acquire(this);
}

bool Mutex::AwaitWithTimeout(Cond cond, Duration timeout) {
  PR_REAL(bool (*)(Mutex*, Cond, Duration), "5Mutex",
          "16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE");
  __tsan_release(this);
  bool met;
  {
    Ignore ignore;
    met = real(this, cond, timeout);
  }
  __tsan_acquire(this);
  return met;
}

bool Mutex::AwaitWithDeadline(Cond cond, Time deadline) {
  PR_REAL(bool (*)(Mutex*, Cond, Time), "5Mutex",
          "17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  __tsan_release(this);
  bool met;
  {
    Ignore ignore;
    met = real(this, cond, deadline);
  }
  __tsan_acquire(this);
  return met;
}

void Mutex::LockWhen(Cond cond) {
  PR_REAL(void (*)(Mutex*, Cond), "5Mutex", "8LockWhenERKNS0_9ConditionE");
  {
    Ignore ignore;
    real(this, cond);
  }
  __tsan_acquire(this);
}

void Mutex::ReaderLockWhen(Cond cond) {
  PR_REAL(void (*)(Mutex*, Cond), "5Mutex", "14ReaderLockWhenERKNS0_9ConditionE");
  {
    Ignore ignore;
    real(this, cond);
  }
  __tsan_acquire(this);
}

bool Mutex::LockWhenWithTimeout(Cond cond, Duration timeout) {
  PR_REAL(bool (*)(Mutex*, Cond, Duration), "5Mutex",
          "19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE");
  bool met;
  {
    Ignore ignore;
    met = real(this, cond, timeout);
  }
  __tsan_acquire(this);  // Locked either way.
  return met;
}

bool Mutex::LockWhenWithDeadline(Cond cond, Time deadline) {
  PR_REAL(bool (*)(Mutex*, Cond, Time), "5Mutex",
          "20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  bool met;
  {
    Ignore ignore;
    met = real(this, cond, deadline);
  }
  __tsan_acquire(this);
  return met;
}

void CondVar::Wait(Mutex* mu) {
  PR_REAL(void (*)(CondVar*, Mutex*), "7CondVar", "4WaitEPNS0_5MutexE");
  __tsan_release(mu);
  {
    Ignore ignore;
    real(this, mu);
  }
  __tsan_acquire(mu);
}

bool CondVar::WaitWithTimeout(Mutex* mu, Duration timeout) {
  PR_REAL(bool (*)(CondVar*, Mutex*, Duration), "7CondVar",
          "15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE");
  __tsan_release(mu);
  bool timed_out;
  {
    Ignore ignore;
    timed_out = real(this, mu, timeout);
  }
  __tsan_acquire(mu);
  return timed_out;
}

bool CondVar::WaitWithDeadline(Mutex* mu, Time deadline) {
  PR_REAL(bool (*)(CondVar*, Mutex*, Time), "7CondVar",
          "16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE");
  __tsan_release(mu);
  bool timed_out;
  {
    Ignore ignore;
    timed_out = real(this, mu, deadline);
  }
  __tsan_acquire(mu);
  return timed_out;
}

ABSL_NAMESPACE_END
}  // namespace absl
