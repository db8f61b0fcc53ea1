/*
 * receiver - the receiver aircraft on its predefined path (paper, Section IV.C): a head-on probe-drogue
 * hit just beneath the canopy at 12 o'clock, at 1.5 m/s closing speed, after which the receiver
 * decelerates to zero relative speed over 0.5 s.
 *
 * Frame: the tanker's (x forward, y right, z down, origin at its CG), which flies straight and level, so
 * the receiver's path is given relative to it. The output is the pose of the probe nozzle tip (origin at
 * the tip's foremost point, x along the probe), the frame of the nozzle part in the master's geometry.
 *
 * Path. The tip moves along +x on the line through the aim point (aim_y, aim_z), starting at
 * x0 = aim_x - approach_distance. With V = closing_speed, T = decel_time, s the time since the start
 * of the experiment and s1 the latched trigger time (also since the start):
 *
 *     before the trigger:  d(s) = V s
 *     after it, tau = s - s1, u = min(tau / T, 1):
 *       linear ramp (decel_profile 0):  v = V (1 - u),            d = V s1 + V T (u - u^2/2)
 *       cubic ramp  (decel_profile 1):  v = V (1 - 3u^2 + 2u^3),  d = V s1 + V T (u - u^3 + u^4/2)
 *
 * and x = x0 + d. Both ramps travel V T / 2 and stop at u = 1; the cubic one also starts and ends with
 * zero deceleration (no jerk spike into the contact). The attitude is a fixed misalignment,
 * q = Rz(probe_yaw) Ry(probe_pitch); the motion stays along +x of the tanker whatever the attitude.
 *
 * Trigger. The master sets the input contact_started to 1 at the communication point where it detects
 * first contact. The first step taken with contact_started > 0.5 latches its start time; the latch is
 * never undone (contact_started going back to 0 changes nothing) until fmi2Reset.
 *
 * Time. Like the glue, the model counts integer nanoseconds since the start (each dt is a whole number
 * of ns), and the latch is a tick count too. Every output is a closed-form function of the two counts,
 * so there is no integration drift, any split into communication steps gives bit-identical outputs at
 * common times, and the ModelState memcpy'd by fmi2GetFMUstate is complete.
 */
#include <math.h>
#include <stdint.h>

#include "model_api.h"

#define TICKS_PER_SECOND 1e9 /* as in the glue */

enum { RAMP_LINEAR = 0, RAMP_CUBIC = 1 };

struct ModelState {
    /* parameters */
    double closing_speed;     /* m/s */
    double decel_time;        /* s */
    int decel_profile;        /* RAMP_LINEAR or RAMP_CUBIC */
    double aim[3];            /* m, tanker frame */
    double approach_distance; /* m */
    double pitch, yaw;        /* rad, probe misalignment */
    /* input */
    double contact_started;   /* > 0.5: trigger */
    /* state */
    int64_t ticks;            /* ns since the start of the experiment */
    int latched;              /* the trigger has been seen */
    int64_t latch_ticks;      /* ns since the start at the trigger */
    double latch_time;        /* s, the trigger's communication point as the glue gave it; -1 before */
};

#include "model_access.h"

static double seconds(int64_t ticks) { return (double)ticks / TICKS_PER_SECOND; }

/* Distance flown since the start (m) and the current closing speed (m/s), from the closed form above. */
static void path(const ModelState *s, double *distance, double *speed) {
    const double V = s->closing_speed, T = s->decel_time;
    double s1, u, ramp;
    if (!s->latched) {
        *distance = V * seconds(s->ticks);
        *speed = V;
        return;
    }
    s1 = seconds(s->latch_ticks);
    u = seconds(s->ticks - s->latch_ticks) / T; /* integer difference: exact */
    if (u > 1.0) u = 1.0;
    if (s->decel_profile == RAMP_CUBIC) {
        ramp = u - u * u * u + 0.5 * u * u * u * u;
        *speed = V * (1.0 - 3.0 * u * u + 2.0 * u * u * u);
    } else {
        ramp = u - 0.5 * u * u;
        *speed = V * (1.0 - u);
    }
    *distance = V * s1 + V * T * ramp;
}

static fmi2Status initialize(ModelState *s, ModelEnv *env) {
    (void)env; /* the bounds of model.toml (closing_speed >= 0, decel_time > 0) are all there is to check */
    s->ticks = 0;
    s->latched = 0;
    s->latch_ticks = 0;
    s->latch_time = -1.0;
    return fmi2OK;
}

static fmi2Status step(ModelState *s, double t, double dt, ModelEnv *env) {
    /* dt = n / 1e9 exactly as the glue computed it, so rounding recovers n */
    int64_t n = (int64_t)llround(dt * TICKS_PER_SECOND);
    if (!s->latched && s->contact_started > 0.5) {
        s->latched = 1;
        s->latch_ticks = s->ticks;
        s->latch_time = t;
        model_log(env, fmi2OK, "contact_started seen at t = %.9f s: decelerating to zero closing speed over %g s",
                  t, s->decel_time);
    }
    s->ticks += n;
    return fmi2OK;
}

/* The computed outputs (computed = true in model.toml); every other get and set is generated from the
 * fields model.toml names (model_access.h). */
static fmi2Status compute_real(const ModelState *s, fmi2ValueReference vr, double *value) {
    double d, v;
    /* q = Rz(yaw) Ry(pitch), scalar first: half-angle products */
    const double cy = cos(0.5 * s->yaw), sy = sin(0.5 * s->yaw);
    const double cp = cos(0.5 * s->pitch), sp = sin(0.5 * s->pitch);
    switch (vr) {
    case VR_probe_x:
        path(s, &d, &v);
        *value = s->aim[0] - s->approach_distance + d;
        break;
    case VR_probe_qw: *value = cy * cp; break;
    case VR_probe_qx: *value = -sy * sp; break;
    case VR_probe_qy: *value = cy * sp; break;
    case VR_probe_qz: *value = sy * cp; break;
    case VR_closing_v:
        path(s, &d, &v);
        *value = v;
        break;
    default: return fmi2Error;
    }
    return fmi2OK;
}

/* the physics above and the generated accessors (model_access.h) */
const ModelDef MODEL_DEF = {.state_size = sizeof(ModelState), .initialize = initialize, .step = step,
                            MODEL_ACCESSORS};
