/* Torque-free conservation through the simulation itself (chl_sim_step, every disturbance torque off):
 * angular momentum in ECI and rotational energy over 300 simulated minutes at 5 ms (3.6e6 RK4 steps)
 * must hold to 1e-9 relative (issue 4, Accuracy). Also the gyrostat (one spinning wheel, no friction,
 * no motor torque): total H in ECI conserved to 1e-9. Prints the achieved drifts. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "chl/sim.h"
#include "chl/quat.h"

static const char *ISS =
    "orbit.tle_line1 = \"1 25544U 98067A   20045.18587073  .00000950  00000-0  25302-4 0  9990\"\n"
    "orbit.tle_line2 = \"2 25544  51.6443 242.7420 0004615 225.0295 296.6842 15.49163961209246\"\n"
    "torques.gravity_gradient = false\ntorques.aero = false\ntorques.srp = false\ntorques.residual_dipole = false\n"
    "sim.env_every = 100000\n";

static chl_sim_t sim;

static double rel_change3(const double a[3], const double b[3])
{
    double d[3] = { a[0] - b[0], a[1] - b[1], a[2] - b[2] };
    return chl_norm3(d) / chl_norm3(b);
}

static int run(const char *name, const char *extra, double tol)
{
    char text[4096], err[256];
    chl_sim_config_t cfg;
    snprintf(text, sizeof text, "%s%s", ISS, extra);
    if (chl_config_parse(text, &cfg, err, sizeof err) || chl_sim_init(&sim, &cfg, err, sizeof err)) {
        printf("test_sim_conservation %s: setup failed: %s\n", name, err);
        return 1;
    }
    double H0[3], E0 = sim.st.energy_j, Hmax = 0, Emax = 0;
    memcpy(H0, sim.st.h_inertial, sizeof H0);
    const uint32_t chunk = 12000;   /* one minute */
    for (int m = 0; m < 300; m++) {
        chl_sim_step(&sim, chunk);
        double dh = rel_change3(sim.st.h_inertial, H0), de = fabs(sim.st.energy_j - E0) / E0;
        if (dh > Hmax) Hmax = dh;
        if (de > Emax) Emax = de;
    }
    int ok = Hmax <= tol && (cfg.n_wheels > 0 || Emax <= tol) && fabs(sim.st.t_s - 18000.0) < 1e-6;
    printf("test_sim_conservation %s: %s steps=%llu max |dH|/|H| = %.3e, max |dE|/E = %.3e%s (tolerance %.0e)\n", name,
           ok ? "ok" : "FAIL", (unsigned long long)sim.st.step, Hmax, Emax,
           cfg.n_wheels ? " (rigid-body energy not conserved with a wheel: not checked)" : "", tol);
    return !ok;
}

int main(void)
{
    int fail = 0;
    /* The paper's Table 1 case (q, omega) with a full, non-diagonal inertia. */
    fail |= run("paper_case",
                "attitude.q_ib = [0.836, -0.029, -0.52, -0.173]\n"
                "attitude.omega_b_rad_s = [0.015707963267948967, -0.006981317007977318, -0.027925268031909273]\n"
                "spacecraft.inertia_kg_m2 = [0.0275, 0.0004, -0.0002, 0.0004, 0.0268, 0.0003, -0.0002, 0.0003, 0.0061]\n",
                1e-9);
    /* A fast tumble about an intermediate-axis-near direction (the hardest case for an integrator). */
    fail |= run("fast_tumble",
                "attitude.q_ib = [0.3, 0.5, -0.7, 0.4]\nattitude.omega_b_rad_s = [0.2, 0.01, -0.15]\n"
                "spacecraft.inertia_kg_m2 = [0.05, 0.001, 0.002, 0.001, 0.035, -0.003, 0.002, -0.003, 0.02]\n",
                1e-9);
    /* Gyrostat: a frictionless wheel spinning at 2000 rpm about a skew axis. */
    fail |= run("gyrostat",
                "attitude.q_ib = [0.836, -0.029, -0.52, -0.173]\nattitude.omega_b_rad_s = [0.02, -0.01, 0.03]\n"
                "spacecraft.inertia_kg_m2 = [0.0275, 0.0004, -0.0002, 0.0004, 0.0268, 0.0003, -0.0002, 0.0003, 0.0061]\n"
                "wheels.inertia_kg_m2 = [2e-5]\nwheels.axis = [0.6, 0.0, 0.8]\nwheels.max_torque_nm = [0.004]\n"
                "wheels.max_speed_rad_s = [700]\nwheels.speed0_rad_s = [209.44]\n",
                1e-9);
    return fail;
}
