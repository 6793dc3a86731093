/* Minimal assertion macros for the C unit tests (no framework: each test is a program
 * that ctest runs; a non-zero exit is a failure).
 *
 *   AVM_CHECK(cond)                     count a failure and print file:line when cond is false
 *   AVM_CHECK_MSG(cond, fmt, ...)       same, with a printf-style explanation
 *   AVM_CHECK_STATUS(expr, expected)    expr is an AvmStatus call; compares by name
 *   AVM_CHECK_CONTAINS(text, needle)    text (a C string) contains needle
 *   AVM_CHECK_NEAR(a, b, tol)           |a - b| <= tol
 *   AVM_TEST_EXIT_CODE()                0 when every check passed, else 1 (prints a summary)
 */
#ifndef AVM_TEST_H
#define AVM_TEST_H

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "avm/avm_core.h"

static int avm_test_failures = 0;
static int avm_test_checks = 0;

#define AVM_CHECK(cond)                                                            \
  do {                                                                             \
    ++avm_test_checks;                                                             \
    if (!(cond)) {                                                                 \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);    \
      ++avm_test_failures;                                                         \
    }                                                                              \
  } while (0)

#define AVM_CHECK_MSG(cond, ...)                                                   \
  do {                                                                             \
    ++avm_test_checks;                                                             \
    if (!(cond)) {                                                                 \
      fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);    \
      fprintf(stderr, __VA_ARGS__);                                                \
      fputc('\n', stderr);                                                         \
      ++avm_test_failures;                                                         \
    }                                                                              \
  } while (0)

#define AVM_CHECK_STATUS(expr, expected)                                           \
  do {                                                                             \
    AvmStatus avm_check_got_ = (expr);                                             \
    AvmStatus avm_check_want_ = (expected);                                        \
    AVM_CHECK_MSG(avm_check_got_ == avm_check_want_, "got %s, expected %s",       \
                  avm_status_name(avm_check_got_), avm_status_name(avm_check_want_)); \
  } while (0)

#define AVM_CHECK_CONTAINS(text, needle)                                           \
  do {                                                                             \
    const char* avm_check_text_ = (text);                                          \
    const char* avm_check_needle_ = (needle);                                      \
    AVM_CHECK_MSG(avm_check_text_ && strstr(avm_check_text_, avm_check_needle_),   \
                  "'%s' does not contain '%s'", avm_check_text_ ? avm_check_text_ : "(null)", \
                  avm_check_needle_);                                              \
  } while (0)

#define AVM_CHECK_NEAR(a, b, tol)                                                  \
  do {                                                                             \
    double avm_check_a_ = (a), avm_check_b_ = (b);                                 \
    AVM_CHECK_MSG(fabs(avm_check_a_ - avm_check_b_) <= (tol), "%.17g vs %.17g",   \
                  avm_check_a_, avm_check_b_);                                     \
  } while (0)

#define AVM_TEST_EXIT_CODE()                                                       \
  (avm_test_failures                                                               \
       ? (fprintf(stderr, "%d of %d check(s) failed\n", avm_test_failures, avm_test_checks), 1) \
       : (printf("all %d checks passed\n", avm_test_checks), 0))

#endif /* AVM_TEST_H */
