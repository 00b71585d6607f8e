/* rs3kit kernel runtime: what every generated kernel shares besides its model.
 *
 * - Philox4x32-10 (Salmon, Moraes, Dror and Shaw 2011), a counter-based
 *   generator: the draw with index i of stream s under key k is a pure
 *   function of (k, s, i), so any thread may compute any draw and the results
 *   do not depend on how the work is split. Checked against Random123's
 *   published known-answer vectors (tests/compile/test_runtime.py).
 * - The standard normal quantile by Wichura's AS 241 (PPND16, relative error
 *   about 1e-16), branch-free so that GCC vectorises it over a lane loop.
 * - Inverse-CDF fills of truncated-normal candidates and Gaussian noise.
 * - Per-candidate risk reductions of the built-in risk measures.
 *
 * Included verbatim into each generated kernel source (so the kernel cache key
 * covers it); nothing here depends on the model.
 */
#include <stdint.h>
#include <string.h>

#define RS3_PHILOX_M0 0xD2511F53u
#define RS3_PHILOX_M1 0xCD9E8D57u
#define RS3_PHILOX_W0 0x9E3779B9u
#define RS3_PHILOX_W1 0xBB67AE85u

/* Ten Philox rounds on the counter (c0, c1, c2, c3) under the key (k0, k1), in
 * place. Scalars, not an array, so that a loop over counters vectorises. */
static inline void rs3_philox(uint32_t *c0, uint32_t *c1, uint32_t *c2, uint32_t *c3,
                              uint32_t k0, uint32_t k1)
{
    uint32_t x0 = *c0, x1 = *c1, x2 = *c2, x3 = *c3;
    for (int r = 0; r < 10; ++r) {
        const uint64_t p0 = (uint64_t)RS3_PHILOX_M0 * x0;
        const uint64_t p1 = (uint64_t)RS3_PHILOX_M1 * x2;
        x0 = (uint32_t)(p1 >> 32) ^ x1 ^ k0;
        x2 = (uint32_t)(p0 >> 32) ^ x3 ^ k1;
        x1 = (uint32_t)p1;
        x3 = (uint32_t)p0;
        k0 += RS3_PHILOX_W0;
        k1 += RS3_PHILOX_W1;
    }
    *c0 = x0;
    *c1 = x1;
    *c2 = x2;
    *c3 = x3;
}

/* Exported for the tests: Philox4x32-10 of one counter. */
void rs3_philox4x32(const uint32_t *counter, const uint32_t *key, uint32_t *out)
{
    uint32_t c0 = counter[0], c1 = counter[1], c2 = counter[2], c3 = counter[3];
    rs3_philox(&c0, &c1, &c2, &c3, key[0], key[1]);
    out[0] = c0;
    out[1] = c1;
    out[2] = c2;
    out[3] = c3;
}

/* 52 random bits as a double strictly inside (0, 1): (k + 1/2) 2^-52, built
 * from the bits (AVX2 has no vector integer-to-double conversion). */
static inline double rs3_unit(uint32_t high, uint32_t low)
{
    const uint64_t bits = 0x3FF0000000000000ull | ((((uint64_t)high << 32) | low) >> 12);
    double one_to_two;
    memcpy(&one_to_two, &bits, sizeof one_to_two);
    return (one_to_two - 1.0) + 0x1p-53;
}

static inline double rs3_poly7(const double *k, double r)
{
    return ((((((k[7] * r + k[6]) * r + k[5]) * r + k[4]) * r + k[3]) * r + k[2]) * r + k[1]) * r
           + k[0];
}

/* Phi^-1(p) for p in (0, 1): AS 241. Every branch is computed and one is
 * selected, so a lane loop around it vectorises (log and sqrt from libmvec). */
static inline double rs3_ndtri(double p)
{
    static const double a[8] = {3.3871328727963666080e0, 1.3314166789178437745e+2,
                                1.9715909503065514427e+3, 1.3731693765509461125e+4,
                                4.5921953931549871457e+4, 6.7265770927008700853e+4,
                                3.3430575583588128105e+4, 2.5090809287301226727e+3};
    static const double b[8] = {1.0, 4.2313330701600911252e+1, 6.8718700749205790830e+2,
                                5.3941960214247511077e+3, 2.1213794301586595867e+4,
                                3.9307895800092710610e+4, 2.8729085735721942674e+4,
                                5.2264952788528545610e+3};
    static const double c[8] = {1.42343711074968357734e0, 4.63033784615654529590e0,
                                5.76949722146069140550e0, 3.64784832476320460504e0,
                                1.27045825245236838258e0, 2.41780725177450611770e-1,
                                2.27238449892691845833e-2, 7.74545014278341407640e-4};
    static const double d[8] = {1.0, 2.05319162663775882187e0, 1.67638483018380384940e0,
                                6.89767334985100004550e-1, 1.48103976427480074590e-1,
                                1.51986665636164571966e-2, 5.47593808499534494600e-4,
                                1.05075007164441684324e-9};
    static const double e[8] = {6.65790464350110377720e0, 5.46378491116411436990e0,
                                1.78482653991729133580e0, 2.96560571828504891230e-1,
                                2.65321895265761230930e-2, 1.24266094738807843860e-3,
                                2.71155556874348757815e-5, 2.01033439929228813265e-7};
    static const double f[8] = {1.0, 5.99832206555887937690e-1, 1.36929880922735805310e-1,
                                1.48753612908506148525e-2, 7.86869131145613259100e-4,
                                1.84631831751005468180e-5, 1.42151175831644588870e-7,
                                2.04426310338993978564e-15};
    const double q = p - 0.5;
    const double rc = 0.180625 - q * q;
    const double central = q * rs3_poly7(a, rc) / rs3_poly7(b, rc);
    const double tail_p = q < 0.0 ? p : 1.0 - p;
    const double r = sqrt(-log(tail_p));
    const double near = rs3_poly7(c, r - 1.6) / rs3_poly7(d, r - 1.6);
    const double far = rs3_poly7(e, r - 5.0) / rs3_poly7(f, r - 5.0);
    const double tail = r <= 5.0 ? near : far;
    return fabs(q) <= 0.425 ? central : (q < 0.0 ? -tail : tail);
}

/* Phi(x) through erfc, with full relative accuracy in the lower tail. */
static inline double rs3_ndtr(double x) { return 0.5 * erfc(-x * 0.70710678118654752440); }

/* Uniform numbers first + h of the sequence (stream, sub), h < count <=
 * RS3_CHUNK, first a multiple of RS3_CHUNK: Philox of the counter (j, j >> 32,
 * stream, sub), j = first / 2 + h, gives numbers first + h and
 * first + RS3_CHUNK / 2 + h (the second only when count asks for it). */
#define RS3_CHUNK 256
static inline void rs3_uniforms(uint64_t first, long count, uint32_t stream, uint32_t sub,
                                uint32_t k0, uint32_t k1, double *u)
{
    const long calls = count < RS3_CHUNK / 2 ? count : RS3_CHUNK / 2;
    #pragma omp simd
    for (long h = 0; h < calls; ++h) {
        const uint64_t j = first / 2 + (uint64_t)h;
        uint32_t c0 = (uint32_t)j, c1 = (uint32_t)(j >> 32), c2 = stream, c3 = sub;
        rs3_philox(&c0, &c1, &c2, &c3, k0, k1);
        u[h] = rs3_unit(c0, c1);
        u[RS3_CHUNK / 2 + h] = rs3_unit(c2, c3);
    }
}

/* Inverse-CDF samples of normals truncated to boxes: n rows of D coordinates.
 *
 * Coordinate d has location loc[d], scale[d] and box [lower[d], upper[d]]
 * (either may be infinite). Intervals in the upper half are mirrored into
 * the lower half, where Phi keeps its relative accuracy: the sample is
 * loc + scale * sign * Phi^-1(Phi(lo) + u (Phi(hi) - Phi(lo))), clamped to the
 * oriented interval and then to the box (the last-bit rounding of the affine
 * map). Sample (i, d) uses uniform number i of the sequence (stream, d), so
 * it does not depend on n, D or the threads. Work goes in chunks of
 * RS3_CHUNK rows of one coordinate: the uniforms in one vector loop, the
 * quantiles in another. */
static void rs3_truncnorm_fill(long n, long D, uint32_t k0, uint32_t k1, uint32_t stream,
                               const double *loc, const double *scale, const double *lower,
                               const double *upper, double *out, int threads)
{
    const long per_dim = (n + RS3_CHUNK - 1) / RS3_CHUNK;
    #pragma omp parallel for schedule(static) num_threads(threads)
    for (long k = 0; k < D * per_dim; ++k) {
        const long d = k / per_dim, start = (k % per_dim) * RS3_CHUNK;
        const long count = n - start < RS3_CHUNK ? n - start : RS3_CHUNK;
        const double a = (lower[d] - loc[d]) / scale[d];
        const double b = (upper[d] - loc[d]) / scale[d];
        const int mirror = a + b > 0.0;
        const double lo = mirror ? -b : a, hi = mirror ? -a : b, sign = mirror ? -1.0 : 1.0;
        const double base = rs3_ndtr(lo), mass = rs3_ndtr(hi) - base;
        const double centre = loc[d], width = scale[d], floor_ = lower[d], ceil_ = upper[d];
        double u[RS3_CHUNK];
        rs3_uniforms((uint64_t)start, count, stream, (uint32_t)d, k0, k1, u);
        #pragma omp simd
        for (long h = 0; h < count; ++h) {
            double z = rs3_ndtri(base + u[h] * mass);
            z = z < lo ? lo : (z > hi ? hi : z);
            const double x = centre + width * (sign * z);
            u[h] = x < floor_ ? floor_ : (x > ceil_ ? ceil_ : x);
        }
        for (long h = 0; h < count; ++h) out[(start + h) * D + d] = u[h];
    }
}

/* Gaussian noise: out[i] = std[i % width] * Phi^-1(u_i), i < count, with
 * uniform number i of the sequence (stream, 0). */
static void rs3_normal_fill(long count, long width, uint32_t k0, uint32_t k1, uint32_t stream,
                            const double *std, double *out, int threads)
{
    const long chunks = (count + RS3_CHUNK - 1) / RS3_CHUNK;
    #pragma omp parallel for schedule(static) num_threads(threads)
    for (long k = 0; k < chunks; ++k) {
        double u[RS3_CHUNK];
        const long start = k * RS3_CHUNK;
        const long size = count - start < RS3_CHUNK ? count - start : RS3_CHUNK;
        rs3_uniforms((uint64_t)start, size, stream, 0u, k0, k1, u);
        #pragma omp simd
        for (long h = 0; h < size; ++h) u[h] = rs3_ndtri(u[h]);
        for (long h = 0; h < size; ++h) out[start + h] = std[(start + h) % width] * u[h];
    }
}

/* Exported for the tests: the fills on their own. */
void rs3_sample_truncnorm(long n, long D, uint32_t k0, uint32_t k1, uint32_t stream,
                          const double *loc, const double *scale, const double *lower,
                          const double *upper, double *out, int threads)
{
    rs3_truncnorm_fill(n, D, k0, k1, stream, loc, scale, lower, upper, out, threads);
}

void rs3_sample_normal(long count, long width, uint32_t k0, uint32_t k1, uint32_t stream,
                       const double *std, double *out, int threads)
{
    rs3_normal_fill(count, width, k0, k1, stream, std, out, threads);
}

/* The risk reductions of the built-in measures, uniform scenario weights. */
enum { RS3_RISK_NONE = 0, RS3_RISK_MEAN = 1, RS3_RISK_VAR = 2, RS3_RISK_CVAR = 3,
       RS3_RISK_WORST = 4 };

static void rs3_sort(double *v, long m)
{
    for (long i = 1; i < m; ++i) {
        const double x = v[i];
        long k = i - 1;
        while (k >= 0 && v[k] > x) {
            v[k + 1] = v[k];
            --k;
        }
        v[k + 1] = x;
    }
}

/* value[n] = risk of row n of cost (N, M). rank is the 0-based order
 * statistic of the VaR (and of the CVaR's VaR); level is the CVaR's gamma.
 * A +inf cost makes the mean, CVaR and worst case +inf; the VaR is +inf only
 * when its order statistic is. Returns how many rows of finite costs got a
 * +inf risk (an overflowing sum: the caller recomputes them rescaled). */
static long rs3_risk(long N, long M, int kind, long rank, double level, const double *cost,
                     double *value, int threads)
{
    long overflowed = 0;
    #pragma omp parallel for schedule(static) num_threads(threads) reduction(+ : overflowed)
    for (long n = 0; n < N; ++n) {
        const double *row = cost + n * M;
        double result;
        int finite = 1;
        for (long m = 0; m < M; ++m) finite &= isfinite(row[m]) != 0;
        if (kind == RS3_RISK_MEAN) {
            double sum = 0.0;
            for (long m = 0; m < M; ++m) sum += row[m];
            result = sum / (double)M;
        } else if (kind == RS3_RISK_WORST) {
            result = row[0];
            for (long m = 1; m < M; ++m) result = row[m] > result ? row[m] : result;
        } else {
            double sorted[M];
            memcpy(sorted, row, (size_t)M * sizeof(double));
            rs3_sort(sorted, M);
            const double var = sorted[rank];
            if (kind == RS3_RISK_VAR || isinf(var)) {
                result = var;
            } else if (isinf(sorted[M - 1])) {
                result = INFINITY;
            } else {
                double excess = 0.0;
                for (long m = rank + 1; m < M; ++m) excess += sorted[m] - var;
                result = var + excess / ((double)M * (1.0 - level));
            }
        }
        value[n] = result;
        overflowed += finite && isinf(result);
    }
    return overflowed;
}

/* Exponential shape weights w_n = exp(-kappa (r_n - min r)) / sum, 0 for a
 * +inf risk (rs3kit.shape.Exponential). Returns the number of finite risks
 * (0: nothing to weight, the weights are not written). */
static long rs3_exponential_weights(long N, double kappa, const double *value, double *weight)
{
    double best = INFINITY;
    long finite = 0;
    for (long n = 0; n < N; ++n) {
        if (isfinite(value[n])) {
            ++finite;
            best = value[n] < best ? value[n] : best;
        }
    }
    if (finite == 0) return 0;
    double total = 0.0;
    #pragma omp simd reduction(+ : total)
    for (long n = 0; n < N; ++n) {
        const double w = isfinite(value[n]) ? exp(-kappa * (value[n] - best)) : 0.0;
        weight[n] = w;
        total += w;
    }
    const double scale = 1.0 / total;
    for (long n = 0; n < N; ++n) weight[n] *= scale;
    return finite;
}

/* Exported for the tests: the exponential weights on their own. */
long rs3_weights_exponential(long N, double kappa, const double *value, double *weight)
{
    return rs3_exponential_weights(N, kappa, value, weight);
}

/* Exported for the tests: the risk reduction on its own. */
long rs3_reduce_risk(long N, long M, int kind, long rank, double level, const double *cost,
                     double *value, int threads)
{
    return rs3_risk(N, M, kind, rank, level, cost, value, threads);
}

/* The Mills ratio Phi(-x) / phi(x) for x >= 5 by its continued fraction
 * 1 / (x + 1 / (x + 2 / (x + 3 / ...))): forty terms give full double
 * precision there (checked against mpmath). */
static inline double rs3_mills(double x)
{
    double t = x;
    for (int k = 40; k > 0; --k) t = x + k / t;
    return 1.0 / t;
}

/* Moments of normals truncated to boxes: coordinate d is N(loc, scale^2)
 * truncated to [lower, upper]; mean[d] and variance[d] receive the truncated
 * moments by the closed form of rs3kit.sampling._truncnorm, mirrored into the
 * lower half: with r_h = phi(high) / mass and r_l = phi(low) / mass, the
 * standardised mean is r_l - r_h and the variance 1 + low r_l - high r_h -
 * mean^2. Deep in the tail (high < -5) the variance is a small difference of
 * terms near high^2, so r_h comes from the Mills ratio's continued fraction
 * (as numpy's comes from the scaled erfc) rather than from erfc, whose few
 * ulp would grow to 1e-7 there. The result agrees with numpy's to about
 * 1e-12 (tested). A narrow interval, where the closed form cancels, is left
 * to the caller's quadrature: the return value counts them (0: every
 * coordinate computed). */
long rs3_truncnorm_moments(long D, const double *loc, const double *scale, const double *lower,
                           const double *upper, double *mean, double *variance)
{
    const double inv_sqrt_2pi = 0.39894228040143267794;
    long narrow = 0;
    for (long d = 0; d < D; ++d) {
        const double a = (lower[d] - loc[d]) / scale[d];
        const double b = (upper[d] - loc[d]) / scale[d];
        const int mirror = a > -b;
        const double low = mirror ? -b : a, high = mirror ? -a : b;
        const int finite_low = isfinite(low), finite_high = isfinite(high);
        const double high0 = finite_high ? high : 0.0;
        const double low0 = finite_low ? low : high0;
        if (finite_low && (high0 - low0) * fmax(1.0, fabs(low0 + high0) * 0.5) < 1.0) {
            ++narrow;
            continue;
        }
        /* phi(low) / phi(high), 0 for an infinite low end. */
        const double density_ratio = finite_low ? exp(-0.5 * (low0 - high0) * (low0 + high0)) : 0.0;
        double ratio_high;
        if (high < -5.0) {
            const double mills_high = rs3_mills(-high);
            const double mills_low = finite_low ? rs3_mills(-low) : 0.0;
            /* Phi(low) / Phi(high) = (R_low / R_high) phi(low) / phi(high). */
            const double tail = mills_low / mills_high * density_ratio;
            ratio_high = 1.0 / (mills_high * (1.0 - tail));
        } else {
            const double mass = rs3_ndtr(high) - rs3_ndtr(low);
            ratio_high = finite_high ? inv_sqrt_2pi * exp(-0.5 * high * high) / mass : 0.0;
        }
        const double ratio_low = ratio_high * density_ratio;
        const double m = ratio_low - ratio_high;
        const double v = 1.0 + low0 * ratio_low - high0 * ratio_high - m * m;
        mean[d] = loc[d] + scale[d] * (mirror ? -m : m);
        variance[d] = scale[d] * scale[d] * v;
    }
    return narrow;
}
