/* Minimal test harness: one executable holds several named tests; ctest
 * runs each as `exe name` in its own process (one crash fails one test).
 *
 *   SP_TEST(round_trip) { ... ASSERT_NEAR(a, b, 1e-12); return 0; }
 *   SP_TEST_MAIN(T(round_trip), T(other))
 *
 * Asserts print both expressions and their values, then fail the test.
 */
#ifndef SPFLOW_SP_TEST_H
#define SPFLOW_SP_TEST_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct sp_test_entry {
  const char *name;
  int (*fn)(void);
} sp_test_entry;

#define SP_TEST(name) static int test_##name(void)
#define T(name)                                                                                    \
  { #name, test_##name }

#define SP__FAIL(...)                                                                              \
  do {                                                                                             \
    fprintf(stderr, "%s:%d: ", __FILE__, __LINE__);                                                \
    fprintf(stderr, __VA_ARGS__);                                                                  \
    fprintf(stderr, "\n");                                                                         \
    return 1;                                                                                      \
  } while (0)

#define ASSERT(c)                                                                                  \
  do {                                                                                             \
    if (!(c)) SP__FAIL("assertion failed: %s", #c);                                                \
  } while (0)
#define ASSERT_MSG(c, ...)                                                                         \
  do {                                                                                             \
    if (!(c)) SP__FAIL(__VA_ARGS__);                                                               \
  } while (0)
#define ASSERT_EQ_INT(a, b)                                                                        \
  do {                                                                                             \
    long long a_ = (long long)(a), b_ = (long long)(b);                                            \
    if (a_ != b_) SP__FAIL("%s == %s failed: %lld != %lld", #a, #b, a_, b_);                       \
  } while (0)
#define ASSERT_STR_EQ(a, b)                                                                        \
  do {                                                                                             \
    const char *a_ = (a), *b_ = (b);                                                               \
    if (!a_ || !b_ || strcmp(a_, b_) != 0)                                                         \
      SP__FAIL("%s == %s failed: \"%s\" != \"%s\"", #a, #b, a_ ? a_ : "(null)",                    \
               b_ ? b_ : "(null)");                                                                \
  } while (0)
/* |a - b| <= tol */
#define ASSERT_NEAR(a, b, tol)                                                                     \
  do {                                                                                             \
    double a_ = (a), b_ = (b), t_ = (tol);                                                         \
    if (!(fabs(a_ - b_) <= t_))                                                                    \
      SP__FAIL("|%s - %s| <= %s failed: %.17g vs %.17g (diff %.3g)", #a, #b, #tol, a_, b_,         \
               fabs(a_ - b_));                                                                     \
  } while (0)
/* |a - b| <= rel |b| */
#define ASSERT_REL(a, b, rel)                                                                      \
  do {                                                                                             \
    double a_ = (a), b_ = (b), r_ = (rel);                                                         \
    if (!(fabs(a_ - b_) <= r_ * fabs(b_)))                                                         \
      SP__FAIL("%s ~ %s within %s failed: %.17g vs %.17g (rel %.3g)", #a, #b, #rel, a_, b_,        \
               fabs(a_ - b_) / fabs(b_));                                                          \
  } while (0)

#define SP_TEST_MAIN(...)                                                                          \
  int main(int argc, char **argv) {                                                                \
    static const sp_test_entry tests_[] = {__VA_ARGS__};                                           \
    const int n_ = (int)(sizeof tests_ / sizeof tests_[0]);                                        \
    int failed_ = 0, ran_ = 0;                                                                     \
    for (int i_ = 0; i_ < n_; i_++) {                                                              \
      if (argc > 1 && strcmp(argv[1], tests_[i_].name) != 0) continue;                             \
      ran_++;                                                                                      \
      int rc_ = tests_[i_].fn();                                                                   \
      fprintf(stderr, "%s %s\n", rc_ ? "FAIL" : "ok  ", tests_[i_].name);                          \
      failed_ += rc_ != 0;                                                                         \
    }                                                                                              \
    if (ran_ == 0) {                                                                               \
      fprintf(stderr, "no test named %s\n", argc > 1 ? argv[1] : "");                              \
      return 2;                                                                                    \
    }                                                                                              \
    return failed_ ? 1 : 0;                                                                        \
  }

#endif
