/* quadadrc: the sine, cosine, minimum and maximum of the compiled integrators' generated code
 * (sim/native.py ``fast_math`` puts this before CasADi's C and calls these instead of libm's).
 *
 * Why: in a Case-1 ladrc run the attitude's sines and cosines took a third of the time as
 * libm calls (glibc's sincos about 12 ns each where three independent ones can overlap),
 * and fmin/fmax are calls too (GCC inlines them only with -ffinite-math-only). Inlined,
 * these interleave with the right-hand side's own arithmetic.
 *
 * The sine and cosine are FreeBSD msun's algorithms (fdlibm): __kernel_sin and __kernel_cos
 * on [-pi/4, pi/4], and the medium case of __ieee754_rem_pio2 (x = n pi/2 + y0 + y1, up to
 * three rounds of Cody and Waite's reduction) for |x| < 2^20 pi/2; their error is below one
 * ulp. They differ from glibc's (itself within about 0.56 ulp) in the last bit of about 2 %
 * of arguments (tests/test_sim_native.py: at most one ulp over about 10^5 arguments from
 * 1e-300 to 1e10, the special values bit for bit). Larger |x|, infinities and NaN go to libm.
 * fmin and fmax keep C99's rule (a quiet NaN argument gives the other one; the generated code
 * makes no signalling NaN), and take maxsd's and minsd's choice between +0 and -0, as glibc.
 *
 * fdlibm's notice, preserved as it asks:
 * ====================================================
 * Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
 *
 * Developed at SunPro, a Sun Microsystems, Inc. business.
 * Permission to use, copy, modify, and distribute this
 * software is freely granted, provided that this notice
 * is preserved.
 * ====================================================
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

static inline uint32_t qa_high(double x) {
  uint64_t u;
  memcpy(&u, &x, 8);
  return (uint32_t)(u >> 32);
}

static inline double qa_fmax(double x, double y) { return (x > y || y != y) ? x : y; }
static inline double qa_fmin(double x, double y) { return (x < y || y != y) ? x : y; }

/* sin(x + y) on [-pi/4, pi/4], y the tail of a reduced argument (__kernel_sin, iy = 1) */
static inline double qa_ksin(double x, double y) {
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
               S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
               S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  double z = x * x, w = z * z, r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6), v = z * x;
  return x - ((z * (0.5 * y - v * r) - y) - v * S1);
}

/* the same without a tail (__kernel_sin, iy = 0) */
static inline double qa_ksin0(double x) {
  const double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
               S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
               S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  double z = x * x, w = z * z, r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6), v = z * x;
  return x + v * (S1 + z * r);
}

/* cos(x + y) on [-pi/4, pi/4] (__kernel_cos) */
static inline double qa_kcos(double x, double y) {
  const double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
               C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
               C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  double z = x * x, w = z * z;
  double r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  double hz = 0.5 * z;
  w = 1.0 - hz;
  return w + (((1.0 - w) - hz) + (z * r - x * y));
}

/* x = n pi/2 + y0 + y1 for pi/4 < |x| < 2^20 pi/2 (the caller checks; ix: |x|'s high word) */
static inline int qa_rem_pio2(double x, uint32_t ix, double *y0, double *y1) {
  const double invpio2 = 6.36619772367581382433e-01, pio2_1 = 1.57079632673412561417e+00,
               pio2_1t = 6.07710050650619224932e-11, pio2_2 = 6.07710050630396597660e-11,
               pio2_2t = 2.02226624879595063154e-21, pio2_3 = 2.02226624871116645580e-21,
               pio2_3t = 8.47842766036889956997e-32;
  double fn = nearbyint(x * invpio2);
  int n = (int)fn;
  double r = x - fn * pio2_1, w = fn * pio2_1t, t;
  int j = (int)(ix >> 20), i;
  *y0 = r - w;
  i = j - (int)((qa_high(*y0) >> 20) & 0x7ff);
  if (i > 16) {                       /* cancellation: the second 33 bits of pi/2 */
    t = r;
    w = fn * pio2_2;
    r = t - w;
    w = fn * pio2_2t - ((t - r) - w);
    *y0 = r - w;
    i = j - (int)((qa_high(*y0) >> 20) & 0x7ff);
    if (i > 49) {                     /* and the third */
      t = r;
      w = fn * pio2_3;
      r = t - w;
      w = fn * pio2_3t - ((t - r) - w);
      *y0 = r - w;
    }
  }
  *y1 = (r - *y0) - w;
  return n;
}

static inline void qa_sincos(double x, double *s, double *c) {
  uint32_t ix = qa_high(x) & 0x7fffffffu;
  if (ix <= 0x3fe921fbu) {                      /* |x| <= about pi/4 */
    if (ix < 0x3e46a09eu) {                     /* |x| < 2^-27 sqrt 2: x and 1 in doubles */
      *s = x;
      *c = 1.0;
      return;
    }
    *s = ix < 0x3e500000u ? x : qa_ksin0(x);
    *c = qa_kcos(x, 0.0);
    return;
  }
  if (ix >= 0x413921fbu) {                      /* |x| >= 2^20 pi/2, infinite or NaN */
    *s = sin(x);
    *c = cos(x);
    return;
  }
  double y0, y1;
  int n = qa_rem_pio2(x, ix, &y0, &y1);
  double ks = qa_ksin(y0, y1), kc = qa_kcos(y0, y1);
  switch (n & 3) {
    case 0: *s = ks; *c = kc; break;
    case 1: *s = kc; *c = -ks; break;
    case 2: *s = -ks; *c = -kc; break;
    default: *s = -kc; *c = ks; break;
  }
}

static inline double qa_sin(double x) {
  double s, c;
  qa_sincos(x, &s, &c);
  return s;
}

static inline double qa_cos(double x) {
  uint32_t ix = qa_high(x) & 0x7fffffffu;
  if (ix <= 0x3fe921fbu)
    return ix < 0x3e46a09eu ? 1.0 : qa_kcos(x, 0.0);
  double s, c;
  qa_sincos(x, &s, &c);
  return c;
}
