/* Private: the library's one thread helper. Work split in two halves, the second in a
 * helper thread; used where items are independent, so the result does not depend on the
 * split. */
#ifndef AVM_PARALLEL_H
#define AVM_PARALLEL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* fn(user, 0, 0, n / 2) and fn(user, 1, n / 2, n): the second in a helper thread when
 * threads >= 2 and n >= 2 (and a thread can be started), both in the calling thread
 * otherwise; returns when both are done. fn must not touch an AvmContext. */
void avm_parallel_halves(int threads, size_t n, void (*fn)(void* user, int part, size_t begin, size_t end),
                         void* user);

#ifdef __cplusplus
}
#endif
#endif
