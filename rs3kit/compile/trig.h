/* rs3kit: sin and cos of doubles for the kernels, inline so that a lane loop
 * vectorises them with no call. A call into libmvec costs more than its
 * throughput: the x86-64 convention saves no vector register across a call,
 * so GCC spills and reloads every live value around each one (the RK4
 * pendulum's time loop stored and reloaded about 100 registers around its 8
 * calls, against 96 arithmetic instructions). Inline, the sine and cosine of
 * one argument also share their reduction and polynomials.
 *
 * Two kinds, chosen by the code generator per angle:
 * - rs3_sin and rs3_cos, for an angle whose sine and cosine are both used:
 *   Cody-Waite reduction by pi/2 in three FMA steps, then fdlibm's kernel
 *   polynomials on [-pi/4, pi/4]; the pair shares the reduction and both
 *   polynomials (GCC merges them). Within 1 ulp of glibc's sin and cos.
 * - rs3_lone_sin and rs3_lone_cos, for an angle of which only one is used:
 *   reduction by pi, then one odd polynomial on [-pi/2, pi/2] and a sign
 *   flip from the parity of the multiple of pi (no quadrant select, no
 *   second polynomial): about 1.9x the throughput of rs3_sin on its own
 *   (0.85 against 1.6 ns per element on one Zen 3 core,
 *   benchmarks/kernel_limits.py), within 2 ulp of glibc.
 * Both for |x| <= 1e5 (tests/compile/test_trig.py), NaN for inf and NaN.
 * Not used by strict builds, which call libm to round exactly like numpy. */
/* Always inlined: a call in a lane loop stops its vectorisation, and GCC's
 * inliner gives up on big kernels (the quadcopter's, interleaved, has 24). */
#define RS3_INLINE static inline __attribute__((always_inline))
RS3_INLINE double rs3_trig_poly_sin(double r, double z)
{
    const double s1 = -1.66666666666666324348e-01, s2 = 8.33333333332248946124e-03,
                 s3 = -1.98412698298579493134e-04, s4 = 2.75573137070700676789e-06,
                 s5 = -2.50507602534068634195e-08, s6 = 1.58969099521155010221e-10;
    const double p = s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)));
    return r + r * z * (s1 + z * p);
}
RS3_INLINE double rs3_trig_poly_cos(double z)
{
    const double c1 = 4.16666666666666019037e-02, c2 = -1.38888888888741095749e-03,
                 c3 = 2.48015872894767294178e-05, c4 = -2.75573143513906633035e-07,
                 c5 = 2.08757232129817482790e-09, c6 = -1.13596475577881948265e-11;
    const double p = z * z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
    const double h = 0.5 * z;
    const double w = 1.0 - h;
    return w + (((1.0 - w) - h) + p);
}
RS3_INLINE double rs3_reduce(double x, double *k)
{
    const double two_over_pi = 0.63661977236758134308;
    const double q = floor(x * two_over_pi + 0.5);
    *k = q;
    double r = fma(-q, 1.5707963267948966192e+00, x);
    r = fma(-q, 6.1232339957367658e-17, r);
    r = fma(-q, -1.4973849048591698e-33, r);
    return r;
}
RS3_INLINE double rs3_sin(double x)
{
    double q;
    const double r = rs3_reduce(x, &q), z = r * r;
    const double s = rs3_trig_poly_sin(r, z), c = rs3_trig_poly_cos(z);
    const double k = q - 4.0 * floor(q * 0.25); /* the quadrant, 0 to 3 */
    const double v = (k == 1.0 || k == 3.0) ? c : s;
    return k >= 2.0 ? -v : v;
}
RS3_INLINE double rs3_cos(double x)
{
    double q;
    const double r = rs3_reduce(x, &q), z = r * r;
    const double s = rs3_trig_poly_sin(r, z), c = rs3_trig_poly_cos(z);
    const double k = (q + 1.0) - 4.0 * floor((q + 1.0) * 0.25);
    const double v = (k == 1.0 || k == 3.0) ? c : s;
    return k >= 2.0 ? -v : v;
}

/* sin(r) = r + r^3 P(r^2) on [-pi/2, pi/2]: P is the minimax polynomial of
 * degree 7 for the relative error of sin (Lawson's iteration on 400
 * Chebyshev nodes in 50-digit arithmetic; 2.8e-19 before rounding the
 * coefficients to double; tests/compile/test_trig.py checks the rounded
 * ones against mpmath). */
RS3_INLINE double rs3_sin_odd(double r)
{
    const double z = r * r;
    const double p =
        -1.66666666666666657415e-01
        + z * (8.33333333333319448e-03
        + z * (-1.98412698412092183e-04
        + z * (2.75573192111370500e-06
        + z * (-2.50521068727841742e-08
        + z * (1.60589397050838440e-10
        + z * (-7.64299147009998000e-13
        + z * 2.72117477679532200e-15))))));
    return fma(r * z, p, r);
}
/* v with its sign flipped where the integer q is odd: the low bit of
 * q + 1.5 * 2^52 (exact for |q| < 2^51), moved to the sign bit. */
RS3_INLINE double rs3_flip(double v, double q)
{
    const double t = q + 6755399441055744.0;
    unsigned long long bits, sign;
    __builtin_memcpy(&bits, &v, sizeof bits);
    __builtin_memcpy(&sign, &t, sizeof sign);
    bits ^= sign << 63;
    __builtin_memcpy(&v, &bits, sizeof v);
    return v;
}
/* x - h pi in three FMA steps (pi split into three doubles). */
RS3_INLINE double rs3_reduce_pi(double x, double h)
{
    double r = fma(-h, 3.14159265358979311600e+00, x);
    r = fma(-h, 1.2246467991473532e-16, r);
    return fma(-h, -2.9947698097183397e-33, r);
}
/* sin(x) = (-1)^q sin(x - q pi), q the nearest integer to x / pi. */
RS3_INLINE double rs3_lone_sin(double x)
{
    const double q = floor(x * 0.31830988618379067154 + 0.5);
    return rs3_flip(rs3_sin_odd(rs3_reduce_pi(x, q)), q);
}
/* cos(x) = (-1)^(q+1) sin(x - (q + 1/2) pi), q = floor(x / pi). */
RS3_INLINE double rs3_lone_cos(double x)
{
    const double q = floor(x * 0.31830988618379067154);
    return rs3_flip(rs3_sin_odd(rs3_reduce_pi(x, q + 0.5)), q + 1.0);
}

/* The same in float, for the float32 kernels: the reduction with float pi/2
 * in three parts, the polynomials truncated to what float resolves. */
RS3_INLINE float rs3_reducef(float x, float *k)
{
    const float q = floorf(x * 0.63661977236758134308f + 0.5f);
    *k = q;
    float r = fmaf(-q, 1.57079637050628662109375f, x);
    r = fmaf(-q, -4.37113900018624283e-8f, r);
    r = fmaf(-q, -1.7151245100059548e-15f, r);
    return r;
}
RS3_INLINE float rs3_trig_poly_sinf(float r, float z)
{
    return r + r * z * (-1.66666666666666324348e-01f
                        + z * (8.33333333332248946124e-03f
                               + z * (-1.98412698298579493134e-04f
                                      + z * 2.75573137070700676789e-06f)));
}
RS3_INLINE float rs3_trig_poly_cosf(float z)
{
    return 1.0f - 0.5f * z
           + z * z * (4.16666666666666019037e-02f
                      + z * (-1.38888888888741095749e-03f
                             + z * (2.48015872894767294178e-05f
                                    + z * -2.75573143513906633035e-07f)));
}
RS3_INLINE float rs3_sinf(float x)
{
    float q;
    const float r = rs3_reducef(x, &q), z = r * r;
    const float s = rs3_trig_poly_sinf(r, z), c = rs3_trig_poly_cosf(z);
    const float k = q - 4.0f * floorf(q * 0.25f);
    const float v = (k == 1.0f || k == 3.0f) ? c : s;
    return k >= 2.0f ? -v : v;
}
RS3_INLINE float rs3_cosf(float x)
{
    float q;
    const float r = rs3_reducef(x, &q), z = r * r;
    const float s = rs3_trig_poly_sinf(r, z), c = rs3_trig_poly_cosf(z);
    const float k = (q + 1.0f) - 4.0f * floorf((q + 1.0f) * 0.25f);
    const float v = (k == 1.0f || k == 3.0f) ? c : s;
    return k >= 2.0f ? -v : v;
}

/* The lone versions in float: the minimax polynomial of degree 3 (6.1e-9
 * relative before rounding), pi in three float parts, the parity from
 * q + 1.5 * 2^23. */
RS3_INLINE float rs3_sin_oddf(float r)
{
    const float z = r * r;
    const float p = -1.66666595500823970e-01f
                    + z * (8.33306623899504400e-03f
                    + z * (-1.98096024607064770e-04f + z * 2.60577977965906800e-06f));
    return fmaf(r * z, p, r);
}
RS3_INLINE float rs3_flipf(float v, float q)
{
    const float t = q + 12582912.0f;
    unsigned int bits, sign;
    __builtin_memcpy(&bits, &v, sizeof bits);
    __builtin_memcpy(&sign, &t, sizeof sign);
    bits ^= sign << 31;
    __builtin_memcpy(&v, &bits, sizeof v);
    return v;
}
RS3_INLINE float rs3_reduce_pif(float x, float h)
{
    float r = fmaf(-h, 3.14159274101257324219f, x);
    r = fmaf(-h, -8.742277657347586e-8f, r);
    return fmaf(-h, -3.4302490200117637e-15f, r);
}
RS3_INLINE float rs3_lone_sinf(float x)
{
    const float q = floorf(x * 0.31830988618379067154f + 0.5f);
    return rs3_flipf(rs3_sin_oddf(rs3_reduce_pif(x, q)), q);
}
RS3_INLINE float rs3_lone_cosf(float x)
{
    const float q = floorf(x * 0.31830988618379067154f);
    return rs3_flipf(rs3_sin_oddf(rs3_reduce_pif(x, q + 0.5f)), q + 1.0f);
}
