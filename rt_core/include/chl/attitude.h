/* Attitude kinematics and gyrostat dynamics (paper eq. 6-8), and the RK4 integrator.
 * State: q_ib (scalar first), omega_b (rad/s), and the axial absolute momentum h_w[i] of each reaction wheel.
 * With J_b the total inertia (wheels locked), J_s = J_b - sum J_w a a^T and h = sum a_i h_w[i], the total
 * angular momentum in body axes is H_b = J_s omega_b + h, and
 *    q_dot = 1/2 E(q) omega                                  (eq. 6-7)
 *    J_s omega_dot = T - omega x (J_s omega + h) - sum a_i u_i (eq. 8, gyrostat form)
 *    h_w_dot[i] = u_i   (motor torque on wheel i, friction included)
 * With no wheels J_s = J_b and this is exactly eq. 8. */
#ifndef CHL_ATTITUDE_H
#define CHL_ATTITUDE_H

#include "chl/quat.h"

/* q_dot = 1/2 E(q) omega (eq. 7), and omega_dot from eq. 8 (gyrostat): Js_inv is J_s^-1, h_b the wheel
 * momentum in body axes, u_b = sum a_i u_i. Inline: evaluated at every RK4 stage. */
static inline void chl_quat_derivative(const double q[4], const double w[3], double qd[4])
{
    /* q_dot = 1/2 E(q) omega with E of eq. 7 (rows: -q2 -q3 -q4 / q1 -q4 q3 / q4 q1 -q2 / -q3 q2 q1). */
    qd[0] = 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2]);
    qd[1] = 0.5 * ( q[0] * w[0] - q[3] * w[1] + q[2] * w[2]);
    qd[2] = 0.5 * ( q[3] * w[0] + q[0] * w[1] - q[1] * w[2]);
    qd[3] = 0.5 * (-q[2] * w[0] + q[1] * w[1] + q[0] * w[2]);
}

static inline void chl_euler_derivative(const double Js[3][3], const double Js_inv[3][3], const double w[3],
                          const double h_b[3], const double T_b[3], const double u_b[3], double wd[3])
{
    double H[3], wxH[3], rhs[3];
    chl_mv3(Js, w, H);
    H[0] += h_b[0]; H[1] += h_b[1]; H[2] += h_b[2];
    chl_cross3(w, H, wxH);
    rhs[0] = T_b[0] - u_b[0] - wxH[0];
    rhs[1] = T_b[1] - u_b[1] - wxH[1];
    rhs[2] = T_b[2] - u_b[2] - wxH[2];
    chl_mv3(Js_inv, rhs, wd);
}

/* Rotational kinetic energy 1/2 omega . J omega (J the rigid inertia, no wheels). */
double chl_rot_energy(const double J[3][3], const double omega_b[3]);
/* Inverse of a symmetric positive definite 3x3 via Cholesky. Returns 0, or -1 if not SPD
 * (a pivot <= 1e-15 * trace) or not symmetric to 1e-12 relative. */
int chl_spd_inverse3(const double J[3][3], double Jinv[3][3]);

/* A plain torque-free or constant-body-torque RK4 step (no wheels), used by tests and benches:
 * advances q, omega by dt with T_b constant in body axes; renormalises q. */
void chl_rk4_rigid_step(const double J[3][3], const double Jinv[3][3], const double T_b[3], double dt,
                        double q[4], double omega_b[3]);
/* Runs n such steps with zero torque (the 300-minute conservation test runs in C through this). */
void chl_rk4_rigid_run(const double J[3][3], const double T_b[3], double dt, unsigned long n,
                       double q[4], double omega_b[3]);

#endif /* CHL_ATTITUDE_H */
