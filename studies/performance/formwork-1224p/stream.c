// The host's memory bandwidth at one and two threads: a STREAM-like triad a = b + s*c over
// arrays of 3 x 128 MB (beyond the 32 MB L3), on one thread and then on two (each its half),
// best of 5 passes, alternated REPS times. Build and run (from the repository root):
//   gcc -O2 -fopenmp -o /tmp/stream studies/performance/formwork-1224p/stream.c && /tmp/stream 5
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#define N (16L * 1024 * 1024)
static double best(double *a, double *b, double *c, int threads) {
  double t_best = 1e9;
  for (int pass = 0; pass < 5; pass++) {
    double t0 = omp_get_wtime();
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long i = 0; i < N; i++) a[i] = b[i] + 3.0 * c[i];
    double t = omp_get_wtime() - t0;
    if (t < t_best) t_best = t;
  }
  return 3.0 * N * sizeof(double) / t_best / 1e9;
}
int main(int argc, char **argv) {
  int reps = argc > 1 ? atoi(argv[1]) : 5;
  double *a = malloc(N * 8), *b = malloc(N * 8), *c = malloc(N * 8);
#pragma omp parallel for num_threads(2) schedule(static)
  for (long i = 0; i < N; i++) { a[i] = 0; b[i] = 1; c[i] = 2; }
  for (int r = 0; r < reps; r++) {
    double one = best(a, b, c, 1), two = best(a, b, c, 2);
    printf("rep %d triad GB/s: one thread %.1f, two threads %.1f, ratio %.2f\n", r + 1, one, two, two / one);
  }
  return a[N / 2] == 7.0 ? 0 : 1;
}
