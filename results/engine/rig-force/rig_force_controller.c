/*
 * Sampled impedance controller exported by synth for problem: rig-force
 * Certificate status: verified
 * Ts = 0.001 s (1000 Hz), Tustin prewarped at 43.982 rad/s, delay 1 sample(s), velocity measured
 * Law, per sample k (SI units: N, m, m/s):
 *   F[k] = H(z) f_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]
 * f_e measured contact force, x_rel = x - x_b measured relative position,
 * v_rel measured relative velocity, x_set set-point. H(z) runs as second-order
 * sections [b0 b1 b2 a0 a1 a2] (a0 = 1) in direct form II transposed.
 * Apply F[k] 1 sample(s) later through a zero-order hold, as the design assumes.
 * Compile without -ffast-math so the arithmetic is that of the reference runtime.
 */
#include "rig_force_controller.h"

static const double rig_force_controller_sos[RIG_FORCE_CONTROLLER_SECTIONS][6] = {
    {0.2229215767774901, -0.34192832639570725, 0.0, 1.0, -0.8521449572881977, 0.0}
};
static const double rig_force_controller_kp = 385.15108799999996;
static const double rig_force_controller_kd = 85.8102576;

void rig_force_controller_reset(rig_force_controller *c)
{
    int i;
    for (i = 0; i < RIG_FORCE_CONTROLLER_SECTIONS; ++i) {
        c->state[i][0] = 0.0;
        c->state[i][1] = 0.0;
    }
}

void rig_force_controller_init(rig_force_controller *c)
{
    int i, j;
    for (i = 0; i < RIG_FORCE_CONTROLLER_SECTIONS; ++i) {
        for (j = 0; j < 6; ++j) {
            c->sos[i][j] = rig_force_controller_sos[i][j];
        }
    }
    c->kp = rig_force_controller_kp;
    c->kd = rig_force_controller_kd;
    rig_force_controller_reset(c);
}

double rig_force_controller_step(rig_force_controller *c, double f_e, double x_rel, double v_rel, double x_set)
{
    double x = f_e;
    double y;
    int i;
    for (i = 0; i < RIG_FORCE_CONTROLLER_SECTIONS; ++i) {
        const double *s = c->sos[i];
        double *w = c->state[i];
        y = s[0] * x + w[0];
        w[0] = s[1] * x - s[4] * y + w[1];
        w[1] = s[2] * x - s[5] * y;
        x = y;
    }
    return x + c->kp * (x_set - x_rel) - c->kd * v_rel;
}
