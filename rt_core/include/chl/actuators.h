/* Actuators: magnetorquer coils (paper eq. 30, T = m x B) and reaction wheels.
 * A coil is single-axis: commanded dipole m_cmd (A m^2, signed along its axis) saturated at max_dipole, and
 * applied only while the coil is on (CAPSat switches its six coils +X,+Y,+Z,-X,-Y,-Z one by one).
 * A wheel has an axis, a spin inertia J_w, a motor torque limit, a speed limit, and viscous + Coulomb
 * friction; its state is the axial absolute momentum h_w (see chl/attitude.h). */
#ifndef CHL_ACTUATORS_H
#define CHL_ACTUATORS_H

#define CHL_MAX_COILS  12
#define CHL_MAX_WHEELS 6

typedef struct {
    double axis_b[3];     /* unit axis, body */
    double max_dipole;    /* A m^2 (> 0) */
} chl_coil_t;

typedef struct {
    double axis_b[3];     /* unit spin axis, body */
    double J_w;           /* spin-axis inertia, kg m^2 */
    double max_torque;    /* N m, motor */
    double max_speed;     /* rad/s, relative to the body */
    double c_visc;        /* viscous friction, N m s */
    double c_coulomb;     /* Coulomb friction, N m */
    double speed0;        /* initial speed relative to the body, rad/s */
    /* the wheel electronics' own speed loop (ACTUATOR wheel_mode = speed), a discrete PI at the step rate as
     * in a wheel's digital controller: 0 and 0 = this wheel takes torque commands only */
    double speed_kp;      /* N m per rad/s */
    double speed_ki;      /* N m per rad (per rad/s of error, per second) */
} chl_wheel_t;

/* Applied dipole (body) of the coils: sum over coils that are on of clamp(cmd, +-max) * axis. */
void chl_coils_dipole(const chl_coil_t *c, int n, const double *cmd, const unsigned char *on, double m_b[3]);
/* Net axial torque on a wheel (motor torque clamped to +-max_torque, zero if it would push |speed| past
 * max_speed, minus viscous and Coulomb friction). speed is relative to the body (rad/s). */
double chl_wheel_torque(const chl_wheel_t *w, double cmd, double speed);
/* Speed mode: the motor torque command of the wheel's PI speed loop for reference ref (rad/s, relative to
 * the body) at measured speed, held over the next dt s; *integ is the loop's integral of the error (rad),
 * advanced only while the command is not saturated (anti-windup by conditional integration). */
double chl_wheel_speed_loop(const chl_wheel_t *w, double ref, double speed, double dt, double *integ);

#endif /* CHL_ACTUATORS_H */
