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
#ifndef RIG_FORCE_CONTROLLER_H
#define RIG_FORCE_CONTROLLER_H

/* number of second-order sections of H(z) */
#define RIG_FORCE_CONTROLLER_SECTIONS 1
/* sample time [s] */
#define RIG_FORCE_CONTROLLER_SAMPLE_TIME 0.001
/* computation delay the design assumes [samples] */
#define RIG_FORCE_CONTROLLER_DELAY_SAMPLES 1

typedef struct {
    double sos[RIG_FORCE_CONTROLLER_SECTIONS][6];   /* H(z) sections: b0 b1 b2 a0 a1 a2 */
    double kp;                       /* [N/m] */
    double kd;                       /* [N s/m] */
    double state[RIG_FORCE_CONTROLLER_SECTIONS][2];  /* direct form II transposed states */
} rig_force_controller;

/* Load the coefficients and zero the state. */
void rig_force_controller_init(rig_force_controller *c);
/* Zero the state, keep the coefficients. */
void rig_force_controller_reset(rig_force_controller *c);
/* One sample: returns the force command F[k] [N]. */
double rig_force_controller_step(rig_force_controller *c, double f_e, double x_rel, double v_rel, double x_set);

#endif /* RIG_FORCE_CONTROLLER_H */
