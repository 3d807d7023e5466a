/* Magnetorquer coils and reaction-wheel motor/friction model. */
#include <math.h>
#include "chl/actuators.h"

void chl_coils_dipole(const chl_coil_t *c, int n, const double *cmd, const unsigned char *on, double m[3])
{
    m[0] = m[1] = m[2] = 0.0;
    for (int i = 0; i < n; i++) {
        if (!on[i]) continue;
        double d = cmd[i];
        if (d > c[i].max_dipole) d = c[i].max_dipole;       /* saturation of the coil driver */
        if (d < -c[i].max_dipole) d = -c[i].max_dipole;
        m[0] += d * c[i].axis_b[0];
        m[1] += d * c[i].axis_b[1];
        m[2] += d * c[i].axis_b[2];
    }
}

double chl_wheel_torque(const chl_wheel_t *w, double cmd, double speed)
{
    double u = cmd;
    if (u > w->max_torque) u = w->max_torque;
    if (u < -w->max_torque) u = -w->max_torque;
    /* At the speed limit the controller refuses torque that would spin the wheel further. */
    if ((speed >= w->max_speed && u > 0) || (speed <= -w->max_speed && u < 0)) u = 0.0;
    double f = w->c_visc * speed;
    if (speed > 0) f += w->c_coulomb;
    else if (speed < 0) f -= w->c_coulomb;
    return u - f;
}

double chl_wheel_speed_loop(const chl_wheel_t *w, double ref, double speed, double dt, double *integ)
{
    double e = ref - speed;
    double u = w->speed_kp * e + w->speed_ki * (*integ + e * dt);
    if (u > w->max_torque) return w->max_torque;
    if (u < -w->max_torque) return -w->max_torque;
    *integ += e * dt; /* saturated: the integral holds, so the loop does not wind up during a long slew */
    return u;
}
