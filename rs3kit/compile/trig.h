/* rs3kit: sin and cos of doubles for the kernels, inline so that a lane loop
 * vectorises them with no call. A call into libmvec costs more than its
 * throughput: the x86-64 convention saves no vector register across a call,
 * so GCC spills and reloads every live value around each one (the RK4
 * pendulum's time loop stored and reloaded about 100 registers around its 8
 * calls, against 96 arithmetic instructions). Inline, the sine and cosine of
 * one argument also share their reduction and polynomials.
 *
 * Cody-Waite reduction by pi/2 in three FMA steps, then fdlibm's kernel
 * polynomials on [-pi/4, pi/4]; within 1 ulp of glibc's sin and cos for
 * |x| <= 1e5 (tests/compile/test_trig.py), NaN for inf and NaN. Not used by
 * strict builds, which call libm to round exactly like numpy. */
static inline double rs3_trig_poly_sin(double r, double z)
{
    const double s1 = -1.66666666666666324348e-01, s2 = 8.33333333332248946124e-03,
                 s3 = -1.98412698298579493134e-04, s4 = 2.75573137070700676789e-06,
                 s5 = -2.50507602534068634195e-08, s6 = 1.58969099521155010221e-10;
    const double p = s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)));
    return r + r * z * (s1 + z * p);
}
static inline double rs3_trig_poly_cos(double z)
{
    const double c1 = 4.16666666666666019037e-02, c2 = -1.38888888888741095749e-03,
                 c3 = 2.48015872894767294178e-05, c4 = -2.75573143513906633035e-07,
                 c5 = 2.08757232129817482790e-09, c6 = -1.13596475577881948265e-11;
    const double p = z * z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
    const double h = 0.5 * z;
    const double w = 1.0 - h;
    return w + (((1.0 - w) - h) + p);
}
static inline double rs3_reduce(double x, double *k)
{
    const double two_over_pi = 0.63661977236758134308;
    const double q = floor(x * two_over_pi + 0.5);
    *k = q;
    double r = fma(-q, 1.5707963267948966192e+00, x);
    r = fma(-q, 6.1232339957367658e-17, r);
    r = fma(-q, -1.4973849048591698e-33, r);
    return r;
}
static inline double rs3_sin(double x)
{
    double q;
    const double r = rs3_reduce(x, &q), z = r * r;
    const double s = rs3_trig_poly_sin(r, z), c = rs3_trig_poly_cos(z);
    const double k = q - 4.0 * floor(q * 0.25); /* the quadrant, 0 to 3 */
    const double v = (k == 1.0 || k == 3.0) ? c : s;
    return k >= 2.0 ? -v : v;
}
static inline double rs3_cos(double x)
{
    double q;
    const double r = rs3_reduce(x, &q), z = r * r;
    const double s = rs3_trig_poly_sin(r, z), c = rs3_trig_poly_cos(z);
    const double k = (q + 1.0) - 4.0 * floor((q + 1.0) * 0.25);
    const double v = (k == 1.0 || k == 3.0) ? c : s;
    return k >= 2.0 ? -v : v;
}

/* The same in float, for the float32 kernels: the reduction with float pi/2
 * in three parts, the polynomials truncated to what float resolves. */
static inline float rs3_reducef(float x, float *k)
{
    const float q = floorf(x * 0.63661977236758134308f + 0.5f);
    *k = q;
    float r = fmaf(-q, 1.57079637050628662109375f, x);
    r = fmaf(-q, -4.37113900018624283e-8f, r);
    r = fmaf(-q, -1.7151245100059548e-15f, r);
    return r;
}
static inline float rs3_trig_poly_sinf(float r, float z)
{
    return r + r * z * (-1.66666666666666324348e-01f
                        + z * (8.33333333332248946124e-03f
                               + z * (-1.98412698298579493134e-04f
                                      + z * 2.75573137070700676789e-06f)));
}
static inline float rs3_trig_poly_cosf(float z)
{
    return 1.0f - 0.5f * z
           + z * z * (4.16666666666666019037e-02f
                      + z * (-1.38888888888741095749e-03f
                             + z * (2.48015872894767294178e-05f
                                    + z * -2.75573143513906633035e-07f)));
}
static inline float rs3_sinf(float x)
{
    float q;
    const float r = rs3_reducef(x, &q), z = r * r;
    const float s = rs3_trig_poly_sinf(r, z), c = rs3_trig_poly_cosf(z);
    const float k = q - 4.0f * floorf(q * 0.25f);
    const float v = (k == 1.0f || k == 3.0f) ? c : s;
    return k >= 2.0f ? -v : v;
}
static inline float rs3_cosf(float x)
{
    float q;
    const float r = rs3_reducef(x, &q), z = r * r;
    const float s = rs3_trig_poly_sinf(r, z), c = rs3_trig_poly_cosf(z);
    const float k = (q + 1.0f) - 4.0f * floorf((q + 1.0f) * 0.25f);
    const float v = (k == 1.0f || k == 3.0f) ? c : s;
    return k >= 2.0f ? -v : v;
}
