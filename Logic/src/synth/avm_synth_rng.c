/* Synthetic cohort: the random streams (splitmix64-seeded xoshiro256**), the lowest layer. */
#include "avm_synth_internal.h"

#include <math.h>


/* splitmix64 step: turns any 64-bit seed into well-mixed state words. */
static uint64_t splitmix64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

static uint64_t rotl64(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void avm_rng_init(AvmRng* rng, uint64_t seed, uint64_t case_index, uint64_t stream) {
  /* Hash the three keys separately so nearby seeds/cases/streams give unrelated states. */
  uint64_t a = seed, b = case_index ^ 0x5851F42D4C957F2Dull, c = stream ^ 0x14057B7EF767814Full;
  uint64_t x = splitmix64(&a) ^ rotl64(splitmix64(&b), 21) ^ rotl64(splitmix64(&c), 42);
  for (int i = 0; i < 4; ++i) rng->s[i] = splitmix64(&x);
  rng->has_spare = 0;
  rng->spare = 0.0;
}

uint64_t avm_rng_next(AvmRng* rng) { /* xoshiro256** (Blackman & Vigna 2018) */
  uint64_t* s = rng->s;
  const uint64_t result = rotl64(s[1] * 5, 7) * 9;
  const uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl64(s[3], 45);
  return result;
}

double avm_rng_uniform(AvmRng* rng) { return (double)(avm_rng_next(rng) >> 11) * 0x1.0p-53; }

double avm_rng_range(AvmRng* rng, double lo, double hi) { return lo + (hi - lo) * avm_rng_uniform(rng); }

int avm_rng_int(AvmRng* rng, int lo, int hi) {
  uint64_t span = (uint64_t)((int64_t)hi - (int64_t)lo + 1);
  return lo + (int)(avm_rng_next(rng) % span); /* bias < span / 2^64, irrelevant here */
}

double avm_rng_normal(AvmRng* rng) {
  if (rng->has_spare) {
    rng->has_spare = 0;
    return rng->spare;
  }
  double u, v, q;
  do {
    u = 2.0 * avm_rng_uniform(rng) - 1.0;
    v = 2.0 * avm_rng_uniform(rng) - 1.0;
    q = u * u + v * v;
  } while (q >= 1.0 || q == 0.0);
  double f = sqrt(-2.0 * log(q) / q);
  rng->spare = v * f;
  rng->has_spare = 1;
  return u * f;
}
