// The cost of a 4-lane AVX blend against bitwise logic and a multiply, on this machine.
//
//   gcc -O2 -o /tmp/blend-cost scripts/blend-cost.c && taskset -c 1 /tmp/blend-cost
//
// Prints the time of six independent `vblendvpd`, six `vandpd` and six `vmulpd` per loop
// iteration (throughput), and of one dependent blend and one dependent and (latency). On
// Sapphire Rapids six blends take three times as long as six ands: a blend is three
// micro-operations there, which is why the kernel chooses between two constants with an and
// and an xor (`Real::select_flip`, src/model/lanes.rs). Compare within one run only.
#include <stdio.h>
#include <time.h>

#define N 200000000L

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

// Nanoseconds per iteration of a loop whose body is `body` (inline assembly).
#define TIME(body, clobbers...)                            \
  ({                                                       \
    double start = now();                                  \
    for (long i = 0; i < N; i++) __asm__ volatile(body ::: clobbers); \
    (now() - start) / N * 1e9;                             \
  })

// Six independent instructions `op SOURCES, %ymm3..8`: throughput.
#define SIX(op, sources)                                                        \
  TIME(op " " sources ",%%ymm3\n" op " " sources ",%%ymm4\n" op " " sources   \
          ",%%ymm5\n" op " " sources ",%%ymm6\n" op " " sources ",%%ymm7\n"   \
          op " " sources ",%%ymm8\n",                                           \
       "xmm3", "xmm4", "xmm5", "xmm6", "xmm7", "xmm8")

int main(void) {
  double blend = SIX("vblendvpd", "%%ymm0,%%ymm1,%%ymm2");
  double and = SIX("vandpd", "%%ymm0,%%ymm1");
  double mul = SIX("vmulpd", "%%ymm0,%%ymm1");
  // One instruction on its own result: latency.
  double blend_latency = TIME("vblendvpd %%ymm3,%%ymm1,%%ymm2,%%ymm3\n", "xmm3");
  double and_latency = TIME("vandpd %%ymm3,%%ymm1,%%ymm3\n", "xmm3");
  printf("6 blendv %.3f ns, 6 and %.3f ns, 6 mul %.3f ns; blendv lat %.3f and lat %.3f\n",
         blend, and, mul, blend_latency, and_latency);
  return 0;
}
