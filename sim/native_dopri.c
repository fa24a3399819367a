/* quadadrc: the whole-run integrator of a closed loop (sim/native.py).
 *
 * Appended to the C that CasADi generates for the closed loop of one structure:
 *   qa_f(t, x, p) -> xdot     the right-hand side (with the rigid body's singularity guard as
 *                             one more state when QA_GUARD: its integral over an output
 *                             interval is positive when |theta| passed the limit in it)
 *   qa_sig(t, x, p) -> s      every signal column; qa_msig the metrics' subset
 * and, for the sampled-data loop (QA_SAMPLED),
 *   qa_measure(xp, d, theta) -> y,  qa_ref(t) -> ref (4x3),
 *   qa_ctrl(t, xc, y, ref, du, closed, theta) -> (lifts, u, xc_next),
 *   qa_f(t, xp, [lifts; d; theta]) -> xpdot (and the guard).
 *
 * The integrator: Dormand and Prince's RK5(4)7M with its first-same-as-last stage, the
 * continuous extension of Hairer, Norsett and Wanner (Solving ODEs I, dopri5) for outputs
 * between steps, and their PI step-size controller (beta 0.04). Error norm: the largest
 * component of |err_i| / (atol + rtol max(|x_i|, |x5_i|)) (max norm); a step is accepted at
 * err <= 1. A step boundary is put at every time the inputs jump (each hold interval when the
 * held inputs vary, each controller sample, the events of the run): the stage at the
 * boundary is evaluated again with the new inputs, the step size is kept (no restart).
 *
 * Statuses (what the CVODES path reports, sim/simulator.py, from the rows kept):
 *   0 ok; 1 a row is not finite or a bounded state passed the bound (stopped after that
 *   row); 2 the singularity guard fired (stopped after that row); 3 more than max_steps
 *   steps within one output interval; 4 the step size fell below what t can resolve.
 */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define QA_OK 0
#define QA_EVENT 1
#define QA_SINGULAR 2
#define QA_MAX_STEPS 3
#define QA_UNDERFLOW 4
#define QA_NO_MEMORY 5
#ifndef QA_MAX_EVENTS
#define QA_MAX_EVENTS 16        /* kinks located per output interval; beyond (chattering),
                                   steps cross them */
#endif
#if defined(__GNUC__) || defined(__clang__)
#define QA_RESTRICT __restrict__
/* -fopenmp-simd (sim/compiled.py native_flags): loops GCC would not vectorise on its own (a
 * max reduction; a loop of many streams); elsewhere the pragma is ignored */
#define QA_SIMD _Pragma("omp simd")
#define QA_SIMD_ERR _Pragma("omp simd reduction(max:err) reduction(+:nan_sum)")
#else
#define QA_RESTRICT
#define QA_SIMD
#define QA_SIMD_ERR
#endif
#ifndef QA_NSW
#define QA_NSW 0
#endif

typedef struct {
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} qa_work;

static int qa_work_alloc(qa_work *k, int (*work)(casadi_int*, casadi_int*, casadi_int*,
                                                 casadi_int*)) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    k->arg = (const casadi_real **) malloc(sizeof(casadi_real *) * (sz_arg + 1));
    k->res = (casadi_real **) malloc(sizeof(casadi_real *) * (sz_res + 1));
    k->iw = (casadi_int *) malloc(sizeof(casadi_int) * (sz_iw + 1));
    k->w = (casadi_real *) malloc(sizeof(casadi_real) * (sz_w + 1));
    return k->arg && k->res && k->iw && k->w;
}

static void qa_work_free(qa_work *k) {
    free(k->arg); free(k->res); free(k->iw); free(k->w);
}

/* Dormand and Prince (1980), Table 2; dense output: Hairer, dopri5.f */
static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                    A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                    A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
static const double A71 = 35.0 / 384.0, A73 = 500.0 / 1113.0, A74 = 125.0 / 192.0,
                    A75 = -2187.0 / 6784.0, A76 = 11.0 / 84.0;
static const double C2 = 0.2, C3 = 0.3, C4 = 0.8, C5 = 8.0 / 9.0;
static const double E1 = 71.0 / 57600.0, E3 = -71.0 / 16695.0, E4 = 71.0 / 1920.0,
                    E5 = -17253.0 / 339200.0, E6 = 22.0 / 525.0, E7 = -1.0 / 40.0;
static const double D1 = -12715105075.0 / 11282082432.0, D3 = 87487479700.0 / 32700410799.0,
                    D4 = -10690763975.0 / 1880347072.0, D5 = 701980252875.0 / 199316789632.0,
                    D6 = -1453857185.0 / 822651844.0, D7 = 69997945.0 / 29380423.0;

typedef struct {
    int n;                          /* states integrated */
    qa_work wk;
    int (*f)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
    double *k1, *k2, *k3, *k4, *k5, *k6, *k7, *ys, *y5, *rc;   /* stages, work, dense */
    double rtol, atol;
    long nfev, nsteps, nrej, nevents;
    double errold;
    /* Kinks: the switching functions of the right-hand side (the arguments of its fmin,
     * fmax, comparisons and fabs, as a - b). qa_f returns them after the derivatives (they
     * are its own subexpressions): a stage buffer holds n derivatives and then nsw values,
     * so k1's tail is their value at the step's start, k7's at the trial end. */
    int nsw;
} qa_rk;

static int qa_rk_alloc(qa_rk *r, int n, int nsw) {
    size_t m = (size_t) n + (size_t) nsw;           /* a stage: derivatives, then kinks */
    r->n = n;
    r->nsw = nsw;
    r->k1 = (double *) calloc(7 * m + 7 * (size_t) n + 1, sizeof(double));
    if (!r->k1) return 0;
    r->k2 = r->k1 + m; r->k3 = r->k2 + m; r->k4 = r->k3 + m; r->k5 = r->k4 + m;
    r->k6 = r->k5 + m; r->k7 = r->k6 + m; r->ys = r->k7 + m; r->y5 = r->ys + n;
    r->rc = r->y5 + n;                                            /* 5 n: rcont1..5 */
    r->nfev = r->nsteps = r->nrej = r->nevents = 0;
    r->errold = 1e-4;
    return 1;
}

static void qa_rk_free(qa_rk *r) {
    free(r->k1);
    qa_work_free(&r->wk);
}

/* Whether a switching function changed sign between stage buffers a and b (strictly: a
 * value at zero, on the surface, is no crossing). */
static int qa_crossed(const qa_rk *r, const double *a, const double *b) {
    int i;
    for (i = 0; i < r->nsw; i++)
        if (a[r->n + i] * b[r->n + i] < 0.0) return 1;
    return 0;
}

static void qa_f_eval(qa_rk *r, double t, const double *x, const double *p, double *xdot) {
    r->wk.arg[0] = &t; r->wk.arg[1] = x; r->wk.arg[2] = p; r->wk.res[0] = xdot;
    r->f(r->wk.arg, r->wk.res, r->wk.iw, r->wk.w, 0);
    r->nfev++;
}

/* One trial step from (t, y) with k1 = f(t, y): y5 and k7 = f(t + h, y5) and the error.
 * The stage buffers never overlap (restrict: the loops vectorise); the error's maximum is a
 * plain comparison (vectorised) and a NaN anywhere is carried by a sum beside it. */
static double qa_try(qa_rk *r, double t, const double *y, const double *p, double h) {
    int i, n = r->n;
    double *QA_RESTRICT ys = r->ys, *QA_RESTRICT y5 = r->y5;
    const double *QA_RESTRICT k1 = r->k1, *QA_RESTRICT k2 = r->k2, *QA_RESTRICT k3 = r->k3,
                 *QA_RESTRICT k4 = r->k4, *QA_RESTRICT k5 = r->k5, *QA_RESTRICT k6 = r->k6,
                 *QA_RESTRICT k7 = r->k7;
    double err = 0.0, nan_sum = 0.0, rtol = r->rtol, atol = r->atol;
    for (i = 0; i < n; i++) ys[i] = y[i] + h * A21 * k1[i];
    qa_f_eval(r, t + C2 * h, ys, p, r->k2);
    for (i = 0; i < n; i++) ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
    qa_f_eval(r, t + C3 * h, ys, p, r->k3);
    for (i = 0; i < n; i++) ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    qa_f_eval(r, t + C4 * h, ys, p, r->k4);
    for (i = 0; i < n; i++)
        ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    qa_f_eval(r, t + C5 * h, ys, p, r->k5);
    for (i = 0; i < n; i++)
        ys[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i]
                            + A65 * k5[i]);
    qa_f_eval(r, t + h, ys, p, r->k6);
    for (i = 0; i < n; i++)
        y5[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i]
                            + A76 * k6[i]);
    qa_f_eval(r, t + h, r->y5, p, r->k7);
    r->nsteps++;
    QA_SIMD_ERR
    for (i = 0; i < n; i++) {
        double e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i]
                        + E7 * k7[i]);
        double a = fabs(y[i]), b = fabs(y5[i]);
        double q = fabs(e) / (atol + rtol * (a > b ? a : b));
        err = q > err ? q : err;
        nan_sum += q;
    }
    /* a NaN wins: the step is then judged not finite */
    return nan_sum != nan_sum ? nan_sum : err;
}

/* The continuous extension of the step just accepted, from y to y5 over h. */
static void qa_dense_prepare(qa_rk *r, const double *QA_RESTRICT y, double h) {
    int i, n = r->n;
    double *QA_RESTRICT c1 = r->rc, *QA_RESTRICT c2 = c1 + n, *QA_RESTRICT c3 = c2 + n,
           *QA_RESTRICT c4 = c3 + n, *QA_RESTRICT c5 = c4 + n;
    const double *QA_RESTRICT k1 = r->k1, *QA_RESTRICT k3 = r->k3, *QA_RESTRICT k4 = r->k4,
                 *QA_RESTRICT k5 = r->k5, *QA_RESTRICT k6 = r->k6, *QA_RESTRICT k7 = r->k7,
                 *QA_RESTRICT y5 = r->y5;
    QA_SIMD
    for (i = 0; i < n; i++) {
        double d = y5[i] - y[i], b = h * k1[i] - d;
        c1[i] = y[i]; c2[i] = d; c3[i] = b; c4[i] = d - h * k7[i] - b;
        c5[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i]
                     + D7 * k7[i]);
    }
}

static void qa_dense(const qa_rk *r, double theta, double *QA_RESTRICT out) {
    int i, n = r->n;
    const double *QA_RESTRICT c1 = r->rc, *QA_RESTRICT c2 = c1 + n, *QA_RESTRICT c3 = c2 + n,
                 *QA_RESTRICT c4 = c3 + n, *QA_RESTRICT c5 = c4 + n;
    double t1 = 1.0 - theta;
    QA_SIMD
    for (i = 0; i < n; i++)
        out[i] = c1[i] + theta * (c2[i] + t1 * (c3[i] + theta * (c4[i] + t1 * c5[i])));
}

/* Hairer's first step from (t, y), k1 = f(t, y) given: the step whose Euler error would be
 * about the tolerance, at most hmax. */
static double qa_first_step(qa_rk *r, double t, const double *y, const double *p, double hmax) {
    int i, n = r->n;
    double d0 = 0.0, d1 = 0.0, d2 = 0.0, h0, h1;
    for (i = 0; i < n; i++) {
        double sc = r->atol + r->rtol * fabs(y[i]);
        d0 = fmax(d0, fabs(y[i]) / sc);
        d1 = fmax(d1, fabs(r->k1[i]) / sc);
    }
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, hmax);
    for (i = 0; i < n; i++) r->ys[i] = y[i] + h0 * r->k1[i];
    qa_f_eval(r, t + h0, r->ys, p, r->k2);
    for (i = 0; i < n; i++) {
        double sc = r->atol + r->rtol * fabs(y[i]);
        d2 = fmax(d2, fabs(r->k2[i] - r->k1[i]) / sc);
    }
    d2 /= h0;
    h1 = (fmax(d1, d2) <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 0.2);
    return fmin(fmin(100.0 * h0, h1), hmax);
}

/* The next step size after one of error err (PI control; Hairer's dopri5 constants). */
static double qa_next_h(qa_rk *r, double h, double err, int accepted) {
    const double beta = 0.04, expo = 0.2 - 0.75 * beta, safe = 0.9;
    double fac11 = pow(err > 0.0 ? err : 1e-10, expo), fac;
    if (accepted) {
        fac = fac11 / pow(r->errold, beta);
        fac = fmax(0.1, fmin(5.0, fac / safe));
        r->errold = fmax(err, 1e-4);
        return h / fac;
    }
    return h / fmin(5.0, fac11 / safe);
}

typedef struct {
    int nx;                 /* states of the loop (written to X) */
    int nq;                 /* + 1 with the guard */
    int np;                 /* p = [d; theta] */
    int nd;                 /* held inputs */
    const double *limit;    /* nx (all the loop's states): |x_i| above it is divergence */
} qa_shape;

/* A row's check: not finite anywhere, or a state beyond its limit (the divergence bound, or
 * the largest double for the states that drift: sim/native.py). One comparison per state,
 * !(|v| <= limit) being true for NaN and infinity too, OR-ed without a branch. */
static int qa_row_event(const qa_shape *s, const double *QA_RESTRICT x) {
    int i, bad = 0;
    const double *QA_RESTRICT lim = s->limit;
    for (i = 0; i < s->nx; i++) bad |= !(fabs(x[i]) <= lim[i]);
    return bad;
}

/* Integrate from (t, y) to tb with inputs p, writing the output rows grid[*next..] that fall
 * in (t, tb] (the one at tb exactly, the others by dense output) into X (rows of nx) and the
 * guard's value there into Q. On return t == tb unless failed. */
static int qa_segment(qa_rk *r, const qa_shape *s, double *t, double *y, const double *p,
                      double tb, double *h, const double *grid, int n_out, int *next,
                      double *X, double *Q, long max_steps, double *fail_t) {
    int n = r->n, i;
    long steps_here = 0;
    int events_here = 0, forced = 0;
    qa_f_eval(r, *t, y, p, r->k1);             /* inputs may have jumped at *t */
    while (*t < tb) {
        double hh = *h, err;
        int last = 0;
        /* no sliver of a step before tb (but a step cut at a kink is taken as cut) */
        if (*t + (forced ? 1.0 : 1.01) * hh >= tb) { hh = tb - *t; last = 1; }
        forced = 0;
        if (hh <= 1e-14 * (fabs(*t) > 1.0 ? fabs(*t) : 1.0)) {
            if (last) { *t = tb; break; }           /* a boundary closer than t resolves */
            *fail_t = *t;
            return QA_UNDERFLOW;
        }
        err = qa_try(r, *t, y, p, hh);
        if (++steps_here > max_steps) {     /* per output interval, as CVODES counts */
            *fail_t = *t;
            return QA_MAX_STEPS;
        }
        if ((err <= 1.0 || !isfinite(err)) && r->nsw && events_here < QA_MAX_EVENTS
            && qa_crossed(r, r->k1, r->k7)) {
            /* A kink inside the step (a switching function changed sign): the step is taken
             * again to just past the first crossing, so that no step straddles one (the
             * embedded estimate under-counts the error of a step across a kink). The
             * crossing: the earliest linear estimate over the functions that changed sign,
             * refined on the continuous extension by bisection. */
            int i, it;
            double lo = 0.0, hi = 1.0;
            for (i = 0; i < r->nsw; i++) {
                double a = r->k1[r->n + i], b = r->k7[r->n + i];
                if (a * b < 0.0) hi = fmin(hi, a / (a - b));
            }
            hi = fmin(1.0, hi * 1.05 + 1e-6);        /* the linear estimate, padded */
            qa_dense_prepare(r, y, hh);
            for (it = 0; it < 48; it++) {
                double mid;
                if (it == 0) {
                    mid = hi;                      /* is the padded estimate past it? */
                } else {
                    /* to 1e-4 of the step: what a step straddles then (a sliver past the
                     * kink) is below its error estimate's reach */
                    if (hi - lo <= 1e-4) break;
                    mid = 0.5 * (lo + hi);
                }
                qa_dense(r, mid, r->ys);
                qa_f_eval(r, *t + mid * hh, r->ys, p, r->k2);
                if (qa_crossed(r, r->k1, r->k2)) hi = mid;
                else if (it == 0) hi = 1.0, lo = mid;   /* not yet: bisect above it */
                else lo = mid;
            }
            /* a kink at the very start (a state on the surface) or at the very end is no
             * straddle: the sliver is below what the step's error can see. Nor is one within
             * 1e-9 s: a loop that slides along a jump of its right-hand side (a projection
             * held at its bound) would otherwise be chased in ever shorter steps toward the
             * surface (Zeno) until the step underflows; there the error control takes over,
             * as without kinks. */
            if (hi < 1.0 - 1e-9 && hi > 1e-6 && hi * hh > 1e-9 * fmax(1.0, fabs(*t))) {
                *h = hi * hh;                /* again, to just past the kink */
                forced = 1;
                events_here++;
                r->nevents++;
                continue;
            }
        }
        if (err <= 1.0 || !isfinite(err)) {
            double t_new = last ? tb : *t + hh;
            /* a grid time within this of t_new is t_new (t is finite: no fmax call a row) */
            double at_end = 1e-12 * (fabs(t_new) > 1.0 ? fabs(t_new) : 1.0);
            /* rows inside the step, by dense output; the row at the step's end exactly */
            int prepared = 0;
            while (grid && *next < n_out && grid[*next] <= t_new + at_end) {
                double *row = X + (size_t) (*next) * s->nx;
                if (fabs(grid[*next] - t_new) <= at_end) {
                    memcpy(row, r->y5, sizeof(double) * s->nx);
                    if (Q) Q[*next] = s->nq > s->nx ? r->y5[s->nx] : 0.0;
                } else if (s->nq == s->nx) {     /* no guard: straight into the row */
                    if (!prepared) { qa_dense_prepare(r, y, hh); prepared = 1; }
                    qa_dense(r, (grid[*next] - *t) / hh, row);
                    if (Q) Q[*next] = 0.0;
                } else {
                    if (!prepared) { qa_dense_prepare(r, y, hh); prepared = 1; }
                    qa_dense(r, (grid[*next] - *t) / hh, r->ys);
                    memcpy(row, r->ys, sizeof(double) * s->nx);
                    if (Q) Q[*next] = r->ys[s->nx];
                }
                (*next)++;
                steps_here = 0;
                events_here = 0;
                if (qa_row_event(s, row)) {
                    memcpy(y, r->y5, sizeof(double) * n);
                    *t = t_new;
                    return QA_EVENT;
                }
                if (Q && s->nq > s->nx && *next >= 2 && Q[*next - 1] - Q[*next - 2] > 0.0) {
                    memcpy(y, r->y5, sizeof(double) * n);
                    *t = t_new;
                    return QA_SINGULAR;
                }
            }
            memcpy(y, r->y5, sizeof(double) * n);
            memcpy(r->k1, r->k7, sizeof(double) * ((size_t) n + r->nsw));  /* FSAL */
            *t = t_new;
            if (isfinite(err)) {       /* not finite: the next row shows it; keep h */
                /* a step cut short at a boundary keeps the size proposed before it */
                double hn = qa_next_h(r, hh, err, 1);
                if (!last || hn > *h) *h = hn;
            }
        } else {
            r->nrej++;
            *h = qa_next_h(r, hh, err, 0);
        }
    }
    return QA_OK;
}

static int qa_signals(int which, int rows, const double *grid, const double *X, int n_hold,
                      const double *D, const double *theta, double *S);

/* A run's end: its counters into stats (the rows written: stats[3]), the signals at those
 * rows, the integrator's memory freed; the run's status (out of memory if the signals'
 * was). */
static int qa_finish(qa_rk *r, int status, int rows, long *stats, int which, const double *grid,
                     const double *X, int n_hold, const double *D, const double *theta,
                     double *S) {
    stats[0] = r->nsteps; stats[1] = r->nrej; stats[2] = r->nfev; stats[3] = rows;
    stats[4] = r->nevents;
    if (qa_signals(which, rows, grid, X, n_hold, D, theta, S) != QA_OK) status = QA_NO_MEMORY;
    qa_rk_free(r);
    return status;
}

/* From t to tb with inputs p, a segment boundary at each event breaks[*b..] inside (t, tb)
 * (the right-hand side jumps there); *b moves past the events used. */
static int qa_through(qa_rk *r, const qa_shape *s, double *t, double *y, const double *p,
                      double tb, double *h, const double *grid, int n_out, int *next,
                      double *X, double *Q, long max_steps, double *fail_t,
                      const double *breaks, int n_breaks, int *b) {
    int status = QA_OK;
    while (*b < n_breaks && breaks[*b] <= *t) (*b)++;
    while (status == QA_OK && *b < n_breaks && breaks[*b] < tb) {
        status = qa_segment(r, s, t, y, p, breaks[*b], h, grid, n_out, next, X, Q, max_steps,
                            fail_t);
        (*b)++;
    }
    if (status == QA_OK)
        status = qa_segment(r, s, t, y, p, tb, h, grid, n_out, next, X, Q, max_steps, fail_t);
    return status;
}

#ifndef QA_SAMPLED
/* The continuous loop over the output grid.
 *   grid[n_out]; x0[nx]; D[n_hold * nd] the held inputs of each output interval (n_hold 1:
 *   held over the whole run) ; theta[np - nd]; breaks[n_breaks] sorted times inside
 *   (grid[0], grid[n_out-1]) where the right-hand side jumps (events); limit[nx];
 *   out: X[n_out * nx], Q[n_out] (the guard's integral; may be NULL without a guard),
 *   S[n_out * ns] (signals: which 0 none, 1 the metrics' subset, 2 all),
 *   stats[5] = steps, rejected, evaluations, rows written, kinks located; fail_t.
 * Returns a status (QA_*). */
int qa_run(int n_out, const double *grid, const double *x0, int n_hold, const double *D,
           const double *theta, int n_breaks, const double *breaks, double rtol,
           double atol, long max_steps, const double *limit,
           double *X, double *Q, int which, double *S, long *stats, double *fail_t) {
    qa_rk r;
    qa_shape s;
    double *y, *p, t, h;
    int next = 1, status = QA_OK, k, b = 0;
    s.nx = QA_NX; s.nq = QA_NQ; s.nd = QA_ND; s.np = QA_NP; s.limit = limit;
    if (!qa_rk_alloc(&r, QA_NQ, QA_NSW) || !qa_work_alloc(&r.wk, qa_f_work))
        return QA_NO_MEMORY;
    r.f = qa_f; r.rtol = rtol; r.atol = atol;
    y = (double *) calloc(QA_NQ + QA_NP + 1, sizeof(double));
    p = y + QA_NQ;
    memcpy(y, x0, sizeof(double) * QA_NX);
    if (QA_NQ > QA_NX) y[QA_NX] = 0.0;
    memcpy(p + QA_ND, theta, sizeof(double) * QA_NTH);
    memcpy(X, x0, sizeof(double) * QA_NX);
    if (Q) Q[0] = 0.0;
    t = grid[0];
    memcpy(p, D, sizeof(double) * QA_ND);
    qa_f_eval(&r, t, y, p, r.k1);
    h = qa_first_step(&r, t, y, p, grid[n_out - 1] - grid[0]);
    if (qa_row_event(&s, X)) { status = QA_EVENT; goto done; }
    if (n_hold > 1) {          /* a segment per output interval, its own inputs */
        for (k = 0; k + 1 < n_out && status == QA_OK; k++) {
            memcpy(p, D + (size_t) k * QA_ND, sizeof(double) * QA_ND);
            status = qa_through(&r, &s, &t, y, p, grid[k + 1], &h, grid, n_out, &next, X, Q,
                                max_steps, fail_t, breaks, n_breaks, &b);
        }
    } else {                   /* one input over the run: segments between the events */
        status = qa_through(&r, &s, &t, y, p, grid[n_out - 1], &h, grid, n_out, &next, X, Q,
                            max_steps, fail_t, breaks, n_breaks, &b);
    }
done:
    status = qa_finish(&r, status, next, stats, which, grid, X, n_hold, D, theta, S);
    free(y);
    return status;
}
#endif

/* The signals at the rows kept, p_k = [d_k; theta] (the last row repeats the last hold). */
static int qa_signals(int which, int rows, const double *grid, const double *X, int n_hold,
                      const double *D, const double *theta, double *S) {
    qa_work ws;
    double *p;
    int k;
    int (*sig)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int) =
        which == 2 ? qa_sig : qa_msig;
    int ns = which == 2 ? QA_NS : QA_NMS;
    if (!which || !S) return QA_OK;
    if (!qa_work_alloc(&ws, which == 2 ? qa_sig_work : qa_msig_work)) return QA_NO_MEMORY;
    p = (double *) calloc(QA_ND + QA_NTH + 1, sizeof(double));
    memcpy(p + QA_ND, theta, sizeof(double) * QA_NTH);
    for (k = 0; k < rows; k++) {
        double tk = grid[k];
        int j = n_hold > 1 ? (k < n_hold ? k : n_hold - 1) : 0;
        memcpy(p, D + (size_t) j * QA_ND, sizeof(double) * QA_ND);
        ws.arg[0] = &tk; ws.arg[1] = X + (size_t) k * QA_NX; ws.arg[2] = p;
        ws.res[0] = S + (size_t) k * ns;
        sig(ws.arg, ws.res, ws.iw, ws.w, 0);
    }
    free(p);
    qa_work_free(&ws);
    return QA_OK;
}

#ifdef QA_SAMPLED
/* The sampled-data loop: at each sample t_k the controller's discrete step (observer
 * update, law, allocation, saturation: qa_ctrl) on what the sensors give (qa_measure), then
 * the plant (qa_f, its states and the guard) over [t_k, t_k+1] with the lifts and the held
 * inputs held. Arrays as in qa_run; H[(n_out - 1) * 8]: the lifts and controls held over
 * each sample. */
int qa_run_sampled(int n_out, const double *grid, const double *x0, int n_hold,
                   const double *D, const double *theta, int n_breaks, const double *breaks,
                   double rtol, double atol, long max_steps, const double *limit,
                   double *X, double *Q, double *H, int which,
                   double *S, long *stats, double *fail_t) {
    qa_rk r;
    qa_shape s;
    qa_work wm, wc, wr;
    double *y, *pin, *xc, *meas, *ref, *du, *closed, t, h;
    int k, b = 0, status = QA_OK, rows = 1, dummy = 0;
    s.nx = QA_NXP; s.nq = QA_NQ; s.nd = QA_ND; s.np = QA_NP; s.limit = limit;
    if (!qa_rk_alloc(&r, QA_NQ, QA_NSW) || !qa_work_alloc(&r.wk, qa_f_work)
        || !qa_work_alloc(&wm, qa_measure_work) || !qa_work_alloc(&wc, qa_ctrl_work)
        || !qa_work_alloc(&wr, qa_ref_work)) return QA_NO_MEMORY;
    r.f = qa_f; r.rtol = rtol; r.atol = atol;
    y = (double *) calloc(QA_NQ + QA_NP + QA_NXC + 4 + 12 + 8 + 1, sizeof(double));
    pin = y + QA_NQ; xc = pin + QA_NP; meas = xc + QA_NXC; ref = meas + 4; du = ref + 12;
    closed = du + 4;
    for (k = 0; k < 4; k++) closed[k] = 1.0;
    memcpy(y, x0, sizeof(double) * QA_NXP);
    if (QA_NQ > QA_NXP) y[QA_NXP] = 0.0;
    memcpy(xc, x0 + QA_NXP, sizeof(double) * QA_NXC);
    memcpy(pin + 4 + QA_ND, theta, sizeof(double) * QA_NTH);
    memcpy(X, x0, sizeof(double) * QA_NX);
    if (Q) Q[0] = 0.0;
    t = grid[0];
    h = -1.0;
    {
        /* the row check covers the whole state: plant and controller */
        qa_shape all = s; all.nx = QA_NX;
        if (qa_row_event(&all, X)) { status = QA_EVENT; goto done; }
    }
    for (k = 0; k + 1 < n_out && status == QA_OK; k++) {
        const double *dk = D + (size_t) (n_hold > 1 ? k : 0) * QA_ND;
        double tk = grid[k], tb = grid[k + 1];
        double *row = X + (size_t) (k + 1) * QA_NX;
        wm.arg[0] = y; wm.arg[1] = dk; wm.arg[2] = theta; wm.res[0] = meas;
        qa_measure(wm.arg, wm.res, wm.iw, wm.w, 0);
        wr.arg[0] = &tk; wr.res[0] = ref;
        qa_ref(wr.arg, wr.res, wr.iw, wr.w, 0);
        wc.arg[0] = &tk; wc.arg[1] = xc; wc.arg[2] = meas; wc.arg[3] = ref; wc.arg[4] = du;
        wc.arg[5] = closed; wc.arg[6] = theta;
        wc.res[0] = H + (size_t) k * 8; wc.res[1] = H + (size_t) k * 8 + 4;
        wc.res[2] = row + QA_NXP;            /* xc_next goes straight into the next row */
        qa_ctrl(wc.arg, wc.res, wc.iw, wc.w, 0);
        memcpy(pin, H + (size_t) k * 8, sizeof(double) * 4);
        memcpy(pin + 4, dk, sizeof(double) * QA_ND);
        if (h < 0.0) {
            qa_f_eval(&r, t, y, pin, r.k1);
            h = qa_first_step(&r, t, y, pin, tb - tk);
        }
        status = qa_through(&r, &s, &t, y, pin, tb, &h, NULL, 0, &dummy, NULL, NULL,
                            max_steps, fail_t, breaks, n_breaks, &b);
        if (status != QA_OK) break;
        memcpy(row, y, sizeof(double) * QA_NXP);
        memcpy(xc, row + QA_NXP, sizeof(double) * QA_NXC);
        if (Q) Q[k + 1] = QA_NQ > QA_NXP ? y[QA_NXP] : 0.0;
        rows = k + 2;
        {
            qa_shape all = s; all.nx = QA_NX;
            if (qa_row_event(&all, row)) { status = QA_EVENT; break; }
        }
        if (Q && QA_NQ > QA_NXP && Q[k + 1] - Q[k] > 0.0) { status = QA_SINGULAR; break; }
    }
done:
    status = qa_finish(&r, status, rows, stats, which, grid, X, n_hold, D, theta, S);
    free(y);
    qa_work_free(&wm); qa_work_free(&wc); qa_work_free(&wr);
    return status;
}
#endif

/* The arithmetic limit's unit, for benchmarks/: n evaluations of the right-hand side at
 * (t, x, p) (the state nudged each time so that nothing is hoisted out of the loop). */
double qa_bench_f(long n, double t, const double *x, const double *p) {
    qa_rk r;
    double acc = 0.0;
    long i;
    if (!qa_rk_alloc(&r, QA_NQ, QA_NSW) || !qa_work_alloc(&r.wk, qa_f_work)) return NAN;
    r.f = qa_f;
    memcpy(r.ys, x, sizeof(double) * QA_NQ);
    for (i = 0; i < n; i++) {
        r.ys[0] = x[0] + 1e-12 * (double) (i & 7);
        qa_f_eval(&r, t, r.ys, p, r.k2);
        acc += r.k2[0];
    }
    qa_rk_free(&r);
    return acc;
}

/* The same over the states a run visits: evaluation i at row i mod rows of X (rows x nq),
 * the time of that row: what the integration's evaluations cost, where the states (and so
 * the branches and the arguments of the functions) change from call to call. */
double qa_bench_f_rows(long n, int rows, const double *T, const double *X, const double *p) {
    qa_rk r;
    double acc = 0.0;
    long i;
    if (rows < 1 || !qa_rk_alloc(&r, QA_NQ, QA_NSW) || !qa_work_alloc(&r.wk, qa_f_work))
        return NAN;
    r.f = qa_f;
    for (i = 0; i < n; i++) {
        long k = i % rows;
        qa_f_eval(&r, T[k], X + (size_t) k * QA_NQ, p, r.k2);
        acc += r.k2[0];
    }
    qa_rk_free(&r);
    return acc;
}

/* A run's metrics vector (sim/metrics.py N_RUN_METRICS, given as QA_NRM): per channel of the
 * four (QA_NCH) the six of qa_channel_metrics, then the control energy and the peak lift. */
_Static_assert(QA_NCH == 4 && QA_NRM == 6 * QA_NCH + 2,
               "the metrics vector: six per channel of four, energy, peak lift");

/* numpy's sum of a[n] (its pairwise summation, numpy/_core/src/umath/loops_utils.h.src:
 * eight accumulators in blocks of up to 128, halves above), so that the metrics' integrals
 * are numpy's to the bit (tested against sim/metrics.py). */
static double qa_pairwise(const double *a, long n) {
    long i;
    if (n < 8) {
        double res = 0.0;
        for (i = 0; i < n; i++) res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8], res;
        for (i = 0; i < 8; i++) r[i] = a[i];
        for (i = 8; i < n - (n % 8); i += 8) {
            r[0] += a[i]; r[1] += a[i + 1]; r[2] += a[i + 2]; r[3] += a[i + 3];
            r[4] += a[i + 4]; r[5] += a[i + 5]; r[6] += a[i + 6]; r[7] += a[i + 7];
        }
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    {
        long n2 = n / 2;
        n2 -= n2 % 8;
        return qa_pairwise(a, n2) + qa_pairwise(a + n2, n - n2);
    }
}

/* The trapezoidal integral of v[n] over t (sim/metrics.py _trapz_rows: the summands
 * 0.5 (v_j+1 + v_j) (t_j+1 - t_j) into w[n - 1], summed as numpy sums). */
static double qa_trapz(int n, const double *t, const double *v, double *w) {
    int j;
    if (n < 2) return 0.0;
    for (j = 0; j + 1 < n; j++) w[j] = 0.5 * (v[j + 1] + v[j]) * (t[j + 1] - t[j]);
    return 0.0 + qa_pairwise(w, n - 1);
}

/* The step metrics of one channel (sim/metrics.py step_metrics_rows: the same operations on
 * each element, in the same order): y_j = Y[j sy], r_j = R[j sr] over t[n]; v, w: work of n.
 * out[6]: rise time, settling time (band: the fraction of the step), overshoot, steady-state
 * error, IAE, ITAE; NaN where StepMetrics has None. */
static void qa_channel_metrics(int n, const double *t, const double *Y, long sy,
                               const double *R, long sr, double band, double *v, double *w,
                               double *out) {
    double y0 = Y[0], step = R[(size_t) (n - 1) * sr] - y0, safe, asafe;
    double smax = -INFINITY, rise, settle, over, tc[2], iae;
    int moving = step != 0.0, snan = 0, k10 = -1, k90 = -1, last = -1, j, kk[2];
    safe = moving ? step : 1.0;
    asafe = fabs(safe);
    for (j = 0; j < n; j++) {
        double y = Y[(size_t) j * sy], ae = fabs(R[(size_t) j * sr] - y), s = (y - y0) / safe;
        v[j] = ae;
        if (s != s) snan = 1;
        else if (s > smax) smax = s;
        if (k10 < 0 && s >= 0.1) k10 = j;
        if (k90 < 0 && s >= 0.9) k90 = j;
        if (ae / asafe > band) last = j;
    }
    iae = qa_trapz(n, t, v, w);
    for (j = 0; j < n; j++) v[j] = t[j] * v[j];
    out[5] = qa_trapz(n, t, v, w);
    out[4] = iae;
    kk[0] = k10; kk[1] = k90;
    for (j = 0; j < 2; j++) {               /* the first crossing, interpolated */
        double level = j ? 0.9 : 0.1;
        int k = kk[j], km = k - 1 > 0 ? k - 1 : 0;
        if (k < 0) { tc[j] = NAN; continue; }
        if (k == 0) { tc[j] = t[0]; continue; }
        {
            double s0 = (Y[(size_t) km * sy] - y0) / safe, s1 = (Y[(size_t) k * sy] - y0) / safe;
            tc[j] = t[km] + (level - s0) * (t[k] - t[km]) / (s1 - s0);
        }
    }
    rise = tc[1] - tc[0];
    if (last < 0) settle = 0.0;             /* never outside the band */
    else if (last == n - 1) settle = NAN;   /* outside at the end: not settled */
    else {
        int nx = last + 1;
        double d0 = fabs(R[(size_t) last * sr] - Y[(size_t) last * sy]) / asafe;
        double d1 = fabs(R[(size_t) nx * sr] - Y[(size_t) nx * sy]) / asafe;
        settle = t[last] + (d0 - band) * (t[nx] - t[last]) / (d0 - d1);
    }
    over = snan ? NAN : (smax - 1.0 > 0.0 ? smax - 1.0 : 0.0) * 100.0;
    out[0] = moving ? rise : NAN;
    out[1] = moving ? settle : NAN;
    out[2] = moving ? over : 0.0;
    out[3] = R[(size_t) (n - 1) * sr] - Y[(size_t) (n - 1) * sy];
}

/* A run's metrics (sim/metrics.py run_metrics) from its rows: the channels' outputs at the
 * state columns cols[4] of X (rows of nx), their references and the four lifts at the
 * columns refs[4], lifts[4] of S (rows of ns). out[QA_NRM]: 6 a channel (qa_channel_metrics),
 * then the control energy (the integral of the sum of the lifts' squares) and the peak
 * lift. Returns QA_NO_MEMORY if its work could not be had. */
int qa_run_metrics(int n, const double *t, const double *X, int nx, const int *cols,
                   const double *S, int ns, const int *refs, const int *lifts, double band,
                   double *out) {
    int c, j, pnan = 0;
    double peak = -INFINITY;
    double *v = (double *) malloc(sizeof(double) * (2 * (size_t) n + 1)), *w;
    if (!v) return QA_NO_MEMORY;
    w = v + n;
    for (c = 0; c < QA_NCH; c++)
        qa_channel_metrics(n, t, X + cols[c], nx, S + refs[c], ns, band, v, w, out + 6 * c);
    for (j = 0; j < n; j++) {
        const double *row = S + (size_t) j * ns;
        double q = 0.0;
        for (c = 0; c < 4; c++) {          /* numpy's sum over the four: in sequence */
            double l = row[lifts[c]];
            q += l * l;
            if (l != l) pnan = 1;
            else if (l > peak) peak = l;     /* (a run of zero lifts: either zero's sign) */
        }
        v[j] = q;
    }
    out[QA_NRM - 2] = qa_trapz(n, t, v, w);
    out[QA_NRM - 1] = pnan ? NAN : peak;
    free(v);
    return QA_OK;
}

#ifndef QA_SAMPLED
/* B runs of one structure in one call (a campaign's batch): run b starts at X0[b], holds
 * D[b] (n_hold rows each), has the numbers TH[b] and its own NBRK[b] events BRK[b]
 * (max_breaks a row). Out: for each run its metrics (MET, B x QA_NRM: qa_run_metrics with the
 * state columns cols[4] and the metric signals' columns refs[4], lifts[4]; written for the
 * runs that wrote every row), its stats, failure time and status (rows written:
 * STATS[5 b + 3]); and when OUTC and SM are given, the trajectories: the state columns
 * cols at every row (OUTC, B x n_out x 4) and the metrics' signals (SM, B x n_out x
 * QA_NMS). Without them a run's rows stay in one buffer reused by the next run. */
int qa_run_batch(int B, int n_out, const double *grid, const double *X0, int n_hold,
                 const double *D, const double *TH, int max_breaks, const double *BRK,
                 const int *NBRK, double rtol, double atol, long max_steps,
                 const double *limit, const int *cols, const int *refs, const int *lifts,
                 double band, double *MET, double *OUTC, double *SM, long *STATS,
                 double *FAIL, int *STATUS) {
    int b, k, j;
    double *X = (double *) malloc(sizeof(double) * (size_t) n_out * QA_NX);
    double *Q = QA_NQ > QA_NX ? (double *) malloc(sizeof(double) * (size_t) n_out) : NULL;
    double *S1 = SM ? NULL : (double *) malloc(sizeof(double) * (size_t) n_out * QA_NMS);
    if (!X || (QA_NQ > QA_NX && !Q) || (!SM && !S1)) {
        free(X); free(Q); free(S1);
        return QA_NO_MEMORY;
    }
    for (b = 0; b < B; b++) {
        long *st = STATS + 5 * (size_t) b;
        double *S = SM ? SM + (size_t) b * n_out * QA_NMS : S1;
        int rows;
        STATUS[b] = qa_run(n_out, grid, X0 + (size_t) b * QA_NX, n_hold,
                           D + (size_t) b * n_hold * QA_ND, TH + (size_t) b * QA_NTH, NBRK[b],
                           BRK + (size_t) b * max_breaks, rtol, atol, max_steps, limit,
                           X, Q, 1, S, st, FAIL + b);
        rows = (int) st[3];
        if (STATUS[b] == QA_OK && rows == n_out
            && qa_run_metrics(n_out, grid, X, QA_NX, cols, S, QA_NMS, refs, lifts, band,
                              MET + (size_t) b * QA_NRM) != QA_OK)
            STATUS[b] = QA_NO_MEMORY;
        if (OUTC)
            for (k = 0; k < rows; k++)
                for (j = 0; j < 4; j++)
                    OUTC[((size_t) b * n_out + k) * 4 + j] = X[(size_t) k * QA_NX + cols[j]];
    }
    free(X);
    free(Q);
    free(S1);
    return QA_OK;
}
#endif
