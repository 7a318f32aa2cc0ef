/*
 * Sampled impedance controller exported by synth for problem: rig-position
 * Certificate status: verified
 * Ts = 0.001 s (1000 Hz), Tustin prewarped at 43.982 rad/s, delay 1 sample(s), velocity measured
 * Law, per sample k (SI units: N, m, m/s):
 *   f[k] = force filter of f_e[k]: none (f = f_e)
 *   F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]
 *   then |F[k]| <= output limit none (runtime.output_limit not set),
 *   |F[k] - F[k-1]| <= rate limit none (runtime.rate_limit not set) times the sample time.
 * f_e is the force the environment exerts on the arm along the contact normal X, X
 * pointing from the robot into the environment (m s^2 X = F + f_e): a wall the tool
 * presses into pushes back, so f_e is negative.
 * Check on the robot: push the tool back toward the robot by hand; f_e on the contact axis
 * must read negative (if positive, negate it).
 * x_rel = x - x_b measured relative position, v_rel measured relative velocity,
 * x_set set-point. H(z) runs as second-order sections [b0 b1 b2 a0 a1 a2] (a0 = 1)
 * in direct form II transposed.
 * Fail-safe: if an input is NaN or infinite, or a state or the command would not be
 * finite, _step changes nothing, sets fault (FAULT_INPUT, FAULT_NUMERIC bits) and
 * returns the last good command; it keeps doing so until _reset. Read c.fault every
 * sample; c.limited says whether the last command was cut by a limit. _reset keeps the
 * last command sent, so the rate limit runs on from it.
 * Apply F[k] 1 sample(s) later through a zero-order hold, as the design assumes.
 * Compile without -ffast-math so the arithmetic is that of the reference runtime.
 */
#include <math.h>
#include "rig_position_controller.h"

static const double rig_position_controller_sos[RIG_POSITION_CONTROLLER_SECTIONS][6] = {
    {0.07945214335670028, -0.11352335890209869, 0.0, 1.0, -0.8538828694848645, 0.0},
    {1.0, -2.1072754732328596, 1.103669418161662, 1.0, -1.9824019202071528, 0.9825584993937919}
};
static const double rig_position_controller_kp = 25148.0;
static const double rig_position_controller_kd = 560.3;

void rig_position_controller_reset(rig_position_controller *c)
{
    int i;
    for (i = 0; i < RIG_POSITION_CONTROLLER_SECTIONS; ++i) {
        c->state[i][0] = 0.0;
        c->state[i][1] = 0.0;
    }
    c->filtered_force = 0.0;
    c->fault = 0;
    c->limited = 0;
}

void rig_position_controller_init(rig_position_controller *c)
{
    int i, j;
    for (i = 0; i < RIG_POSITION_CONTROLLER_SECTIONS; ++i) {
        for (j = 0; j < 6; ++j) {
            c->sos[i][j] = rig_position_controller_sos[i][j];
        }
    }
    c->kp = rig_position_controller_kp;
    c->kd = rig_position_controller_kd;
    c->last_output = 0.0;
    rig_position_controller_reset(c);
}

double rig_position_controller_step(rig_position_controller *c, double f_e, double x_rel, double v_rel, double x_set)
{
    double nw[RIG_POSITION_CONTROLLER_SECTIONS][2];
    double x, y, u, filtered;
    int i;
    if (c->fault) {
        return c->last_output;
    }
    if (!(isfinite(f_e) && isfinite(x_rel) && isfinite(v_rel) && isfinite(x_set))) {
        c->fault |= RIG_POSITION_CONTROLLER_FAULT_INPUT;
        return c->last_output;
    }
    x = f_e;
    filtered = x;
    for (i = 0; i < RIG_POSITION_CONTROLLER_SECTIONS; ++i) {
        const double *s = c->sos[i];
        const double *w = c->state[i];
        y = s[0] * x + w[0];
        nw[i][0] = s[1] * x - s[4] * y + w[1];
        nw[i][1] = s[2] * x - s[5] * y;
        x = y;
    }
    u = x + c->kp * (x_set - x_rel) - c->kd * v_rel;
    if (!(isfinite(u) && isfinite(filtered))) {
        c->fault |= RIG_POSITION_CONTROLLER_FAULT_NUMERIC;
        return c->last_output;
    }
    for (i = 0; i < RIG_POSITION_CONTROLLER_SECTIONS; ++i) {
        if (!(isfinite(nw[i][0]) && isfinite(nw[i][1]))) {
            c->fault |= RIG_POSITION_CONTROLLER_FAULT_NUMERIC;
            return c->last_output;
        }
    }
    for (i = 0; i < RIG_POSITION_CONTROLLER_SECTIONS; ++i) {
        c->state[i][0] = nw[i][0];
        c->state[i][1] = nw[i][1];
    }
    c->filtered_force = filtered;
    c->limited = 0;
    c->last_output = u;
    return u;
}
