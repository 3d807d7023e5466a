/* Attitude kinematics (eq. 6-7), Euler's equation in gyrostat form (eq. 8), and a rigid-body RK4. */
#include <string.h>
#include "chl/attitude.h"
#include "chl/quat.h"

double chl_rot_energy(const double J[3][3], const double w[3])
{
    double Jw[3];
    chl_mv3(J, w, Jw);
    return 0.5 * chl_dot3(w, Jw);
}

int chl_spd_inverse3(const double J[3][3], double Ji[3][3])
{
    double tr = J[0][0] + J[1][1] + J[2][2];
    if (!(tr > 0)) return -1;
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (fabs(J[i][j] - J[j][i]) > 1e-12 * tr) return -1;
    /* Cholesky J = L L^T; a pivot that is not clearly positive means J is not SPD. */
    double L[3][3] = { { 0 } };
    for (int i = 0; i < 3; i++)
        for (int j = 0; j <= i; j++) {
            double s = J[i][j];
            for (int k = 0; k < j; k++) s -= L[i][k] * L[j][k];
            if (i == j) {
                if (!(s > 1e-15 * tr)) return -1;
                L[i][i] = sqrt(s);
            } else {
                L[i][j] = s / L[j][j];
            }
        }
    /* J^-1 = L^-T L^-1, with L^-1 by forward substitution. */
    double Li[3][3] = { { 0 } };
    for (int i = 0; i < 3; i++) {
        Li[i][i] = 1.0 / L[i][i];
        for (int j = 0; j < i; j++) {
            double s = 0;
            for (int k = j; k < i; k++) s -= L[i][k] * Li[k][j];
            Li[i][j] = s / L[i][i];
        }
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = (i > j ? i : j); k < 3; k++) s += Li[k][i] * Li[k][j];
            Ji[i][j] = s;
        }
    return 0;
}

static void rigid_deriv(const double J[3][3], const double Ji[3][3], const double T[3], const double q[4],
                        const double w[3], double qd[4], double wd[3])
{
    static const double zero[3] = { 0, 0, 0 };
    chl_quat_derivative(q, w, qd);
    chl_euler_derivative(J, Ji, w, zero, T, zero, wd);
}

void chl_rk4_rigid_step(const double J[3][3], const double Ji[3][3], const double T[3], double dt,
                        double q[4], double w[3])
{
    double kq[4][4], kw[4][3], qs[4], ws[3];
    static const double c[4] = { 0.0, 0.5, 0.5, 1.0 };
    for (int s = 0; s < 4; s++) {
        if (s == 0) {
            memcpy(qs, q, sizeof qs);
            memcpy(ws, w, sizeof ws);
        } else {
            for (int i = 0; i < 4; i++) qs[i] = q[i] + c[s] * dt * kq[s - 1][i];
            for (int i = 0; i < 3; i++) ws[i] = w[i] + c[s] * dt * kw[s - 1][i];
        }
        rigid_deriv(J, Ji, T, qs, ws, kq[s], kw[s]);
    }
    for (int i = 0; i < 4; i++) q[i] += dt / 6.0 * (kq[0][i] + 2 * kq[1][i] + 2 * kq[2][i] + kq[3][i]);
    for (int i = 0; i < 3; i++) w[i] += dt / 6.0 * (kw[0][i] + 2 * kw[1][i] + 2 * kw[2][i] + kw[3][i]);
    chl_quat_normalize(q);
}

void chl_rk4_rigid_run(const double J[3][3], const double T[3], double dt, unsigned long n, double q[4], double w[3])
{
    double Ji[3][3];
    if (chl_spd_inverse3(J, Ji) != 0) return;
    for (unsigned long k = 0; k < n; k++) chl_rk4_rigid_step(J, Ji, T, dt, q, w);
}
