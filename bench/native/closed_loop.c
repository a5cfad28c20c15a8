/* The paper-linear closed loop (Mazur, Plaskonka, Kaczmarek 2015) in C99: the native floor.
 *
 * State y = (theta[3], theta'[3], s, u); params = kp[3], kd[3], rate, l2, l3, m2, m3, g,
 * radius, rise. RTR arm of section 5 (variant "physical", M23 = m3 l3 cos(theta3)/2), helix (42)
 * by arc length (u = s), s_d = rate t (43), q2d = q3d = 0.
 *   kinematic law (36), consistent form: theta'_ref = (Pbar J)^-1 (xi'_d - K_p e_xi),
 *     Pbar rows T/(1 - kappa q2), N + tau q3 T/(1 - kappa q2), B - tau q2 T/(1 - kappa q2);
 *   theta''_ref: complex step of theta'_ref along (1, theta', s', u') (exact to rounding);
 *   dynamic law (37): u = M theta''_ref + C theta'_ref + D - K_d (theta' - theta'_ref);
 *   plant (1): theta'' = M^-1 (u - C theta' - D);  s' = (T, J theta')/(1 - kappa q2), u' = s'.
 * 3x3 systems are solved by Cramer's rule (closed form). */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include <complex.h>
#include <math.h>
#include <time.h>

typedef double complex cx;
static const double H = 1e-30; /* complex step */

typedef struct { double kp[3], kd[3], rate, l2, l3, m2, m3, g, a, b; } Params;

static Params unpack(const double *p) {
    Params q = {{p[0], p[1], p[2]}, {p[3], p[4], p[5]}, p[6], p[7], p[8], p[9], p[10], p[11], p[12], p[13]};
    return q;
}

/* x = A^-1 v for a complex 3x3 A, by Cramer's rule */
static void solve3c(cx A[3][3], const cx v[3], cx x[3]) {
    cx c00 = A[1][1] * A[2][2] - A[1][2] * A[2][1];
    cx c01 = A[1][2] * A[2][0] - A[1][0] * A[2][2];
    cx c02 = A[1][0] * A[2][1] - A[1][1] * A[2][0];
    cx det = A[0][0] * c00 + A[0][1] * c01 + A[0][2] * c02;
    cx inv = 1.0 / det;
    x[0] = (v[0] * c00 + A[0][1] * (v[2] * A[1][2] - v[1] * A[2][2]) + A[0][2] * (v[1] * A[2][1] - v[2] * A[1][1])) * inv;
    x[1] = (A[0][0] * (v[1] * A[2][2] - v[2] * A[1][2]) + v[0] * c01 + A[0][2] * (v[2] * A[1][0] - v[1] * A[2][0])) * inv;
    x[2] = (A[0][0] * (v[2] * A[1][1] - v[1] * A[2][1]) + A[0][1] * (v[1] * A[2][0] - v[2] * A[1][0]) + v[0] * c02) * inv;
}

/* the same for a real 3x3 */
static void solve3(double A[3][3], const double v[3], double x[3]) {
    double c00 = A[1][1] * A[2][2] - A[1][2] * A[2][1];
    double c01 = A[1][2] * A[2][0] - A[1][0] * A[2][2];
    double c02 = A[1][0] * A[2][1] - A[1][1] * A[2][0];
    double inv = 1.0 / (A[0][0] * c00 + A[0][1] * c01 + A[0][2] * c02);
    x[0] = (v[0] * c00 + A[0][1] * (v[2] * A[1][2] - v[1] * A[2][2]) + A[0][2] * (v[1] * A[2][1] - v[2] * A[1][1])) * inv;
    x[1] = (A[0][0] * (v[1] * A[2][2] - v[2] * A[1][2]) + v[0] * c01 + A[0][2] * (v[2] * A[1][0] - v[1] * A[2][0])) * inv;
    x[2] = (A[0][0] * (v[2] * A[1][1] - v[1] * A[2][1]) + A[0][1] * (v[1] * A[2][0] - v[2] * A[1][0]) + v[0] * c02) * inv;
}

/* helix frame r, T, N, B at u (closed form below (42)); kappa = a/c^2, tau = b/c^2 */
static void frame(const Params *P, cx u, cx r[3], cx T[3], cx N[3], cx B[3]) {
    double c = sqrt(P->a * P->a + P->b * P->b);
    cx cu = ccos(u / c), su = csin(u / c);
    r[0] = P->a * cu; r[1] = P->a * su; r[2] = P->b * u / c;
    T[0] = -P->a * su / c; T[1] = P->a * cu / c; T[2] = P->b / c;
    N[0] = -cu; N[1] = -su; N[2] = 0;
    B[0] = P->b * su / c; B[1] = -P->b * cu / c; B[2] = P->a / c;
}

/* end-effector p = k(theta) and Jacobian J of the RTR (section 5) */
static void kinematics(const Params *P, const cx th[3], cx p[3], cx J[3][3]) {
    cx s1 = csin(th[0]), c1 = ccos(th[0]), s3 = csin(th[2]), c3 = ccos(th[2]);
    cx rho = P->l3 * c3 + P->l2;
    p[0] = c1 * rho; p[1] = s1 * rho; p[2] = P->l3 * s3 + th[1];
    J[0][0] = -s1 * rho; J[0][1] = 0; J[0][2] = -c1 * s3 * P->l3;
    J[1][0] = c1 * rho;  J[1][1] = 0; J[1][2] = -s1 * s3 * P->l3;
    J[2][0] = 0;         J[2][1] = 1; J[2][2] = c3 * P->l3;
}

/* theta'_ref(t, theta, s, u) of (36), consistent form; analytic, so complex arguments allowed */
static void theta_dot_ref(const Params *P, cx t, const cx th[3], cx s, cx u, cx out[3]) {
    double c2 = P->a * P->a + P->b * P->b, kappa = P->a / c2, tau = P->b / c2;
    cx r[3], T[3], N[3], B[3], p[3], J[3][3], A[3][3], v[3];
    frame(P, u, r, T, N, B);
    kinematics(P, th, p, J);
    cx d0 = p[0] - r[0], d1 = p[1] - r[1], d2 = p[2] - r[2];
    cx q2 = N[0] * d0 + N[1] * d1 + N[2] * d2, q3 = B[0] * d0 + B[1] * d1 + B[2] * d2;
    v[0] = P->rate - P->kp[0] * (s - P->rate * t);
    v[1] = -P->kp[1] * q2;
    v[2] = -P->kp[2] * q3;
    cx a = 1.0 / (1.0 - kappa * q2);
    cx Pb[3][3];
    for (int k = 0; k < 3; k++) {
        Pb[0][k] = a * T[k];
        Pb[1][k] = N[k] + tau * q3 * a * T[k];
        Pb[2][k] = B[k] - tau * q2 * a * T[k];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            A[i][j] = Pb[i][0] * J[0][j] + Pb[i][1] * J[1][j] + Pb[i][2] * J[2][j];
    solve3c(A, v, out);
}

void rhs(double t, const double *y, double *dy, const double *params) {
    Params P = unpack(params);
    const double *th = y, *dth = y + 3, s = y[6], u = y[7];
    double c2 = P.a * P.a + P.b * P.b, kappa = P.a / c2;
    /* path rate s' = (T, J theta')/(1 - kappa q2) */
    cx thc[3] = {th[0], th[1], th[2]}, r[3], T[3], N[3], B[3], p[3], J[3][3];
    frame(&P, u, r, T, N, B);
    kinematics(&P, thc, p, J);
    double q2 = creal(N[0] * (p[0] - r[0]) + N[1] * (p[1] - r[1]) + N[2] * (p[2] - r[2])), Jd[3];
    for (int i = 0; i < 3; i++) Jd[i] = creal(J[i][0] * dth[0] + J[i][1] * dth[1] + J[i][2] * dth[2]);
    double ds = creal(T[0] * Jd[0] + T[1] * Jd[1] + T[2] * Jd[2]) / (1.0 - kappa * q2);
    /* theta'_ref and theta''_ref by one complex step along (1, theta', s', u') */
    cx thz[3] = {th[0] + I * H * dth[0], th[1] + I * H * dth[1], th[2] + I * H * dth[2]}, z[3];
    theta_dot_ref(&P, t + I * H, thz, s + I * H * ds, u + I * H * ds, z);
    double ref[3] = {creal(z[0]), creal(z[1]), creal(z[2])};
    double dref[3] = {cimag(z[0]) / H, cimag(z[1]) / H, cimag(z[2]) / H};
    /* M, C, D of the RTR, variant "physical" */
    double s3 = sin(th[2]), c3 = cos(th[2]);
    double M[3][3] = {{P.m2 * P.l2 * P.l2 / 3 + P.m3 * (P.l2 * P.l2 + P.l3 * P.l3 * c3 * c3 / 3 + P.l2 * P.l3 * c3), 0, 0},
                      {0, P.m2 + P.m3, 0.5 * P.m3 * P.l3 * c3},
                      {0, 0.5 * P.m3 * P.l3 * c3, P.m3 * P.l3 * P.l3 / 3}};
    double h = 0.5 * P.m3 * P.l2 * P.l3 * s3 + P.m3 * P.l3 * P.l3 * s3 * c3 / 3;
    double C[3][3] = {{-dth[2] * h, 0, -dth[0] * h}, {0, 0, -dth[2] * 0.5 * P.m3 * P.l3 * s3}, {dth[0] * h, 0, 0}};
    double D[3] = {0, (P.m2 + P.m3) * P.g, 0.5 * P.g * P.m3 * P.l3 * c3};
    /* torque (37), then the plant (1) */
    double rest[3];
    for (int i = 0; i < 3; i++) {
        double torque = D[i] - P.kd[i] * (dth[i] - ref[i]);
        for (int j = 0; j < 3; j++) torque += M[i][j] * dref[j] + C[i][j] * ref[j];
        rest[i] = torque - D[i] - (C[i][0] * dth[0] + C[i][1] * dth[1] + C[i][2] * dth[2]);
    }
    for (int i = 0; i < 3; i++) dy[i] = dth[i];
    solve3(M, rest, dy + 3);
    dy[6] = ds;
    dy[7] = ds;
}

/* Seconds per rhs call, over n calls on a state that varies from call to call. */
double bench_rhs(int n, const double *y0, const double *params) {
    double y[8], dy[8], acc = 0;
    for (int k = 0; k < 8; k++) y[k] = y0[k];
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (int i = 0; i < n; i++) {
        y[i & 7] += 1e-9 * (double)(i & 15);
        rhs(1e-3 * i, y, dy, params);
        acc += dy[3] + dy[7];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    volatile double sink = acc;
    (void)sink;
    return ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / n;
}
