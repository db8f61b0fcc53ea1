/*
 * droptest - the dropping plate of the RPsDT validation experiment (paper, Section III, eq. (3)):
 *
 *     m z'' = F_c - c z' - m g
 *
 * A steel plate of mass m runs on a vertical rail. It is released from rest at height z0 and falls
 * under gravity g against viscous damping c (rail friction and air, lumped). When it reaches the
 * tennis ball, the contact force F_c - measured by the robot's force/torque sensor in the lab, or
 * computed by the emulated specimen - pushes it back up. The plate is the numerical substructure; the
 * ball is the physical one.
 *
 * Datum: z is the height of the plate's LOWER contact surface above the base plate on which the ball
 * rests. Contact with a ball of diameter D therefore begins when z < D, and D - z is the ball's
 * deformation. z and F_c are positive up.
 *
 * Co-simulation handshake (explicit, as in the paper): F_c is the force measured at the start of the
 * pseudostep and is held constant over the whole communication step. For the master's predictor and
 * stiffness couplings the plate also takes dF_c/dt (fmi2SetRealInputDerivatives, canInterpolateInputs)
 * and K_c = -dF_c/dz, and then feels F_c + dF_c/dt tau - K_c (z - z_i) at every integrator stage. The step is split into
 * n = ceil(dt/h - 1e-9) equal substeps of at most h, each one step of the chosen integrator.
 * With the paper's numbers (h = h_c = 0.2 ms, the master stepping h_s = 0.01 ms in free flight and
 * h_c in contact) every communication step is exactly one explicit Euler step of the paper's size.
 *
 * The output a is computed from the current state and the current input, (F_c - c v)/m - g: after a
 * step it is the acceleration at the end of that step with the force that was held over it; if the
 * master then sets a new F_c, a follows it at once (a depends directly on F_c, as modelDescription.xml
 * declares). The ModelState below is everything the model remembers, so the glue's memcpy of it is a
 * complete FMU state.
 */
#include <math.h>

#include "model_api.h"

enum { EULER = 0, RK4 = 1, SYMPLECTIC_EULER = 2 };


struct ModelState {
    /* parameters */
    double m;       /* kg */
    double c;       /* N s/m */
    double g;       /* m/s^2 */
    double z0;      /* m */
    double v0;      /* m/s */
    double h;       /* s, largest substep */
    int integrator; /* EULER, RK4 or SYMPLECTIC_EULER */
    /* inputs: the force, held over each step unless its rate or the stiffness K_c is given */
    double F_c;     /* N */
    double K_c;     /* N/m, -dF_c/dz */
    double F_rate;  /* N/s, dF_c/dt from fmi2SetRealInputDerivatives */
    double tau;     /* s since F_rate was set */
    double z_ref;   /* m, z when F_rate was set */
    /* continuous state */
    double z;       /* m */
    double v;       /* m/s */
    /* bookkeeping */
    int n_substeps; /* since initialization, saturating */
};

#include "model_access.h"

/* The contact force at height z, tau after the rate was set: F_c held (eq. (3)), or the first-order
 * hold and interface stiffness of the master's predictor / stiffness coupling. With neither given it is
 * F_c itself, so the held-force runs are the same to the bit. */
static double contact_force(const ModelState *s, double z, double tau) {
    if (s->F_rate == 0.0 && s->K_c == 0.0) return s->F_c;
    return s->F_c + s->F_rate * tau - s->K_c * (z - s->z_ref);
}

/* z'' from eq. (3); the only place the physics is written down. */
static double acceleration_f(const ModelState *s, double f, double v) {
    return (f - s->c * v) / s->m - s->g;
}


static fmi2Status initialize(ModelState *s, ModelEnv *env) {
    if (!(s->m > 0.0)) {
        model_log(env, fmi2Error, "m = %g kg: the plate mass must be positive", s->m);
        return fmi2Error;
    }
    s->z = s->z0;
    s->v = s->v0;
    s->z_ref = s->z0;
    s->tau = 0.0;
    s->n_substeps = 0;
    return fmi2OK;
}

/* One substep of length dt; the force at each stage from contact_force (F_c when held). */
static void substep(ModelState *s, double dt) {
    double z = s->z, v = s->v, t0 = s->tau;
    switch (s->integrator) {
    case RK4: {
        /* classical Runge-Kutta 4 on y = (z, v), y' = (v, acceleration(z, v, tau)) */
        double k1z = v, k1v = acceleration_f(s, contact_force(s, z, t0), v);
        double k2z = v + 0.5 * dt * k1v;
        double k2v = acceleration_f(s, contact_force(s, z + 0.5 * dt * k1z, t0 + 0.5 * dt), k2z);
        double k3z = v + 0.5 * dt * k2v;
        double k3v = acceleration_f(s, contact_force(s, z + 0.5 * dt * k2z, t0 + 0.5 * dt), k3z);
        double k4z = v + dt * k3v;
        double k4v = acceleration_f(s, contact_force(s, z + dt * k3z, t0 + dt), k4z);
        s->z = z + dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        s->v = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        break;
    }
    case SYMPLECTIC_EULER:
        /* velocity first, then position with the new velocity (semi-implicit Euler) */
        s->v = v + dt * acceleration_f(s, contact_force(s, z, t0), v);
        s->z = z + dt * s->v;
        break;
    default:
        /* explicit Euler, as in the paper: acceleration from the state at the start of the step */
        s->z = z + dt * v;
        s->v = v + dt * acceleration_f(s, contact_force(s, z, t0), v);
        break;
    }
    s->tau = t0 + dt;
}

static fmi2Status step(ModelState *s, double t, double dt, ModelEnv *env) {
    double sub;
    long i, n;
    if (model_substeps(env, dt, s->h, &n, &sub) != fmi2OK) return fmi2Error;
    for (i = 0; i < n; ++i) {
        substep(s, sub);
    }
    model_count_substeps(&s->n_substeps, n);
    if (!isfinite(s->z) || !isfinite(s->v)) {
        model_log(env, fmi2Discard, "the plate state became non-finite in the step from t = %.9g s (z = %g m, "
                  "v = %g m/s, F_c = %g N)", t, s->z, s->v, s->F_c);
        return fmi2Discard;
    }
    return fmi2OK;
}

/* The one computed variable (computed = true in model.toml); every other get and set is generated from
 * the fields model.toml names (model_access.h). */
static fmi2Status compute_real(const ModelState *s, fmi2ValueReference vr, double *value) {
    (void)vr; /* VR_a */
    *value = acceleration_f(s, contact_force(s, s->z, s->tau), s->v);
    return fmi2OK;
}

/* fmi2SetRealInputDerivatives: the first derivative of F_c, from now and the plate's height now. */
static fmi2Status set_real_derivative(ModelState *s, fmi2ValueReference vr, int order, double value, ModelEnv *env) {
    if (vr != VR_F_c || order != 1) {
        model_log(env, fmi2Error, "only the first derivative of F_c can be set (value reference %u, order %d)", vr,
                  order);
        return fmi2Error;
    }
    s->F_rate = value;
    s->tau = 0.0;
    s->z_ref = s->z;
    return fmi2OK;
}

/* the physics above, the generated accessors (model_access.h) and the input derivatives */
const ModelDef MODEL_DEF = {.state_size = sizeof(ModelState), .initialize = initialize, .step = step,
                            MODEL_ACCESSORS, .set_real_derivative = set_real_derivative};
