/* The paper's Fig. 5 closed loop written the straightforward way, in scalar C:
 * reference, CTLC (exact form, clip at the limit), model plant by RK4 with one step per
 * control period, sin/cos wherever a heading is used. No folding of matrix products, no
 * reuse of sines. It is the baseline the Rust loop is benchmarked against, and an
 * independent implementation its result is checked against. */
#include <math.h>

typedef struct {
    double G[9], E[9];      /* row-major 3x3 */
    double P[12];           /* allocation H'^T (H' H'^T)^-1, row-major 4x3 */
    double GiHp[12];        /* G^-1 H', row-major 3x4 */
    double GiE[9], Gi[9];   /* G^-1 E, G^-1 */
    double mass;
    double kp[3], kv[3];
    double u_limit;
    double radius, rate;    /* circle of eq. (21) */
    double period;
    int steps;
} fig5_params;

static void mv3(const double *A, const double *x, double *y) {
    for (int i = 0; i < 3; i++) {
        y[i] = 0.0;
        for (int j = 0; j < 3; j++) y[i] += A[3 * i + j] * x[j];
    }
}

static double wrap(double a) {
    const double pi = 3.14159265358979323846;
    while (a > pi) a -= 2.0 * pi;
    while (a <= -pi) a += 2.0 * pi;
    return a;
}

static void deriv(const fig5_params *p, const double *x, const double *u, double *dx) {
    double c = cos(x[2]), s = sin(x[2]);
    const double *v = x + 3;
    dx[0] = c * v[0] - s * v[1];
    dx[1] = s * v[0] + c * v[1];
    dx[2] = v[2];
    double cor[3] = {-p->mass * v[2] * v[1], p->mass * v[2] * v[0], 0.0};
    double a[3], b[3];
    mv3(p->GiE, v, a);
    mv3(p->Gi, cor, b);
    for (int i = 0; i < 3; i++) {
        double f = 0.0;
        for (int j = 0; j < 4; j++) f += p->GiHp[4 * i + j] * u[j];
        dx[3 + i] = f - a[i] - b[i];
    }
}

/* Runs the loop from (0, -0.5, 0) at rest; returns the largest position error, m, and
 * writes the largest |u_i| applied, V. */
double omnitrack_fig5_c(const fig5_params *p, double *peak_u) {
    double x[6] = {0.0, -0.5, 0.0, 0.0, 0.0, 0.0};
    double max_e2 = 0.0, peak = 0.0;
    for (int k = 0; k <= p->steps; k++) {
        double t = k * p->period;
        double sw = sin(p->rate * t), cw = cos(p->rate * t);
        double xd[3] = {p->radius * sw, -p->radius * cw, 0.0};
        double vd[3] = {p->radius * p->rate * cw, p->radius * p->rate * sw, 0.0};
        double ad[3] = {-p->radius * p->rate * p->rate * sw, p->radius * p->rate * p->rate * cw, 0.0};
        double c = cos(x[2]), s = sin(x[2]);
        const double *v = x + 3;
        double e[3] = {x[0] - xd[0], x[1] - xd[1], wrap(x[2] - xd[2])};
        double xdot[3] = {c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]};
        double aw[3];
        for (int i = 0; i < 3; i++) aw[i] = ad[i] - p->kv[i] * (xdot[i] - vd[i]) - p->kp[i] * e[i];
        double ab[3] = {c * aw[0] + s * aw[1] + v[2] * v[1], -s * aw[0] + c * aw[1] - v[2] * v[0], aw[2]};
        double ga[3], ev[3];
        mv3(p->G, ab, ga);
        mv3(p->E, v, ev);
        double tau[3] = {ga[0] + ev[0] - p->mass * v[2] * v[1], ga[1] + ev[1] + p->mass * v[2] * v[0], ga[2] + ev[2]};
        double u[4];
        for (int i = 0; i < 4; i++) {
            u[i] = 0.0;
            for (int j = 0; j < 3; j++) u[i] += p->P[3 * i + j] * tau[j];
            if (u[i] > p->u_limit) u[i] = p->u_limit;
            if (u[i] < -p->u_limit) u[i] = -p->u_limit;
        }
        double e2 = e[0] * e[0] + e[1] * e[1];
        if (e2 > max_e2) max_e2 = e2;
        if (k == p->steps) break;
        for (int i = 0; i < 4; i++)
            if (fabs(u[i]) > peak) peak = fabs(u[i]);
        double k1[6], k2[6], k3[6], k4[6], y[6];
        double h = p->period;
        deriv(p, x, u, k1);
        for (int i = 0; i < 6; i++) y[i] = x[i] + 0.5 * h * k1[i];
        deriv(p, y, u, k2);
        for (int i = 0; i < 6; i++) y[i] = x[i] + 0.5 * h * k2[i];
        deriv(p, y, u, k3);
        for (int i = 0; i < 6; i++) y[i] = x[i] + h * k3[i];
        deriv(p, y, u, k4);
        for (int i = 0; i < 6; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    *peak_u = peak;
    return sqrt(max_e2);
}
