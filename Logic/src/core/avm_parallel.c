/* The thread helper (avm_parallel.h), on POSIX threads. */
#include "avm_parallel.h"

#include <pthread.h>

typedef struct HalfJob {
  void (*fn)(void* user, int part, size_t begin, size_t end);
  void* user;
  size_t begin, end;
} HalfJob;

static void* run_half(void* arg) {
  HalfJob* job = (HalfJob*)arg;
  job->fn(job->user, 1, job->begin, job->end);
  return NULL;
}

void avm_parallel_halves(int threads, size_t n, void (*fn)(void* user, int part, size_t begin, size_t end),
                         void* user) {
  const size_t half = n / 2;
  if (threads >= 2 && n >= 2) {
    HalfJob job = {fn, user, half, n};
    pthread_t helper;
    if (pthread_create(&helper, NULL, run_half, &job) == 0) {
      fn(user, 0, 0, half);
      pthread_join(helper, NULL);
      return;
    } /* no thread: both halves here */
  }
  fn(user, 0, 0, half);
  fn(user, 1, half, n);
}
