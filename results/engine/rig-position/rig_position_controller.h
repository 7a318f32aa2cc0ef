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
#ifndef RIG_POSITION_CONTROLLER_H
#define RIG_POSITION_CONTROLLER_H

/* 1 when the exported design was verified, 0 when it was exported with --force */
#define RIG_POSITION_CONTROLLER_VERIFIED 1
/* number of second-order sections of H(z) */
#define RIG_POSITION_CONTROLLER_SECTIONS 2
/* sample time [s] */
#define RIG_POSITION_CONTROLLER_SAMPLE_TIME 0.001
/* computation delay the design assumes [samples] */
#define RIG_POSITION_CONTROLLER_DELAY_SAMPLES 1
/* fault bits: an input was NaN or infinite; a state or the command would not be finite */
#define RIG_POSITION_CONTROLLER_FAULT_INPUT 1
#define RIG_POSITION_CONTROLLER_FAULT_NUMERIC 2
/* limited bits: the last command was cut to the output limit; to the rate limit */
#define RIG_POSITION_CONTROLLER_LIMITED_OUTPUT 1
#define RIG_POSITION_CONTROLLER_LIMITED_RATE 2

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double sos[RIG_POSITION_CONTROLLER_SECTIONS][6];   /* H(z) sections: b0 b1 b2 a0 a1 a2 */
    double kp;                       /* [N/m] */
    double kd;                       /* [N s/m] */
    double state[RIG_POSITION_CONTROLLER_SECTIONS][2];  /* direct form II transposed states */
    double filtered_force;           /* force filter state f[k-1] [N] */
    double last_output;              /* last good command [N] */
    int fault;                       /* 0, or fault bits: the command is held until reset */
    int limited;                     /* limited bits of the last command */
} rig_position_controller;

/* Load the coefficients and zero the state. */
void rig_position_controller_init(rig_position_controller *c);
/* Zero the state and the force filter, clear the fault; keep the coefficients and
   the last command sent, from which the rate limit runs on. */
void rig_position_controller_reset(rig_position_controller *c);
/* One sample: returns the force command F[k] [N] (the last good one while c->fault is set). */
double rig_position_controller_step(rig_position_controller *c, double f_e, double x_rel, double v_rel, double x_set);

#ifdef __cplusplus
}
#endif

#endif /* RIG_POSITION_CONTROLLER_H */
