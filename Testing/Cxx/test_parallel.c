/* The thread helper (private: core/avm_parallel.c): avm_parallel_halves calls fn on [0, n/2)
 * as part 0 and [n/2, n) as part 1, every item once, with one thread or two, for any n. */
#include <pthread.h>
#include <stdlib.h>

#include "avm_parallel.h"
#include "avm_test.h"

typedef struct Record {
  size_t n;
  int* hits;            /* per item: how often it was visited */
  int calls[2];         /* per part: how often fn ran */
  size_t begin[2], end[2];
  pthread_t thread[2];  /* the thread each part ran on */
} Record;

static void visit(void* user, int part, size_t begin, size_t end) {
  Record* r = (Record*)user;
  if (part < 0 || part > 1) return;
  r->calls[part]++;
  r->begin[part] = begin;
  r->end[part] = end;
  r->thread[part] = pthread_self();
  for (size_t i = begin; i < end && i < r->n; ++i) r->hits[i]++; /* parts never overlap: no race */
}

int main(void) {
  int two_threads_seen = 0;
  for (int threads = 0; threads <= 3; ++threads)
    for (size_t n = 0; n <= 67; n += (n < 10 ? 1 : 19)) {
      Record r;
      memset(&r, 0, sizeof r);
      r.n = n;
      r.hits = (int*)calloc(n ? n : 1, sizeof *r.hits);
      avm_parallel_halves(threads, n, visit, &r);
      AVM_CHECK_MSG(r.calls[0] == 1 && r.calls[1] == 1, "threads %d n %zu: parts ran %d and %d times", threads, n,
                    r.calls[0], r.calls[1]);
      AVM_CHECK(r.begin[0] == 0 && r.end[0] == n / 2 && r.begin[1] == n / 2 && r.end[1] == n);
      int once = 1;
      for (size_t i = 0; i < n; ++i) once &= r.hits[i] == 1;
      AVM_CHECK_MSG(once, "threads %d n %zu: an item was not visited exactly once", threads, n);
      int same_thread = pthread_equal(r.thread[0], r.thread[1]) != 0;
      /* part 0 always runs in the calling thread; one thread (or n < 2): part 1 too */
      AVM_CHECK(pthread_equal(r.thread[0], pthread_self()));
      if (threads < 2 || n < 2) AVM_CHECK_MSG(same_thread, "threads %d n %zu: a helper thread was used", threads, n);
      if (threads >= 2 && n >= 2 && !same_thread) two_threads_seen = 1;
      free(r.hits);
    }
  /* a thread can fail to start (then both halves run here), but not on every call */
  AVM_CHECK(two_threads_seen);
  return AVM_TEST_EXIT_CODE();
}
