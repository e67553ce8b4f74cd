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
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
int main(){
  long n=200000000;
  double t0=now();
  for(long i=0;i<n;i++){ __asm__ volatile(
   "vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm3\n vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm4\n vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm5\n vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm6\n"
   "vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm7\n vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm8\n":::"xmm3","xmm4","xmm5","xmm6","xmm7","xmm8");}
  double t1=now();
  for(long i=0;i<n;i++){ __asm__ volatile(
   "vandpd %%ymm0,%%ymm1,%%ymm3\n vandpd %%ymm0,%%ymm1,%%ymm4\n vandpd %%ymm0,%%ymm1,%%ymm5\n vandpd %%ymm0,%%ymm1,%%ymm6\n"
   "vandpd %%ymm0,%%ymm1,%%ymm7\n vandpd %%ymm0,%%ymm1,%%ymm8\n":::"xmm3","xmm4","xmm5","xmm6","xmm7","xmm8");}
  double t2=now();
  for(long i=0;i<n;i++){ __asm__ volatile(
   "vmulpd %%ymm0,%%ymm1,%%ymm3\n vmulpd %%ymm0,%%ymm1,%%ymm4\n vmulpd %%ymm0,%%ymm1,%%ymm5\n vmulpd %%ymm0,%%ymm1,%%ymm6\n"
   "vmulpd %%ymm0,%%ymm1,%%ymm7\n vmulpd %%ymm0,%%ymm1,%%ymm8\n":::"xmm3","xmm4","xmm5","xmm6","xmm7","xmm8");}
  double t3=now();
  for(long i=0;i<n;i++){ __asm__ volatile(
   "vblendvpd %%ymm3,%%ymm1,%%ymm2,%%ymm3\n":::"xmm3");}
  double t4=now();
  for(long i=0;i<n;i++){ __asm__ volatile(
   "vandpd %%ymm3,%%ymm1,%%ymm3\n":::"xmm3");}
  double t5=now();
  printf("6 blendv %.3f ns, 6 and %.3f ns, 6 mul %.3f ns; blendv lat %.3f and lat %.3f\n",(t1-t0)/n*1e9,(t2-t1)/n*1e9,(t3-t2)/n*1e9,(t4-t3)/n*1e9,(t5-t4)/n*1e9);
}
