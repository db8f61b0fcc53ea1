/*
 * hose_drogue - the tanker's hose-and-drogue numerical substructure of the AAR scenario (paper,
 * Section IV): a refuelling hose paid out to 27 m from the tow point p = [-21.14, 0, 0.5] m of a tanker in
 * straight level flight at 8000 m and 200 m/s, with a paradrogue on a damped ball joint at its end. The
 * input is the contact wrench the probe puts on the drogue (measured in the lab x 300, or emulated); the
 * outputs are the drogue pose, the ball joint, the hose tensions at both ends and the hose shape.
 *
 * Frames, state layout and the files of this model: hd_model.h. Physics: hd_dynamics.c (equations of
 * motion), hd_aero.c (drag coefficients and their sources), hd_trim.c (the static start). This file holds
 * the FMI callbacks: derived quantities and the trim at initialization, the substepping integrators,
 * and the value accessors. Parameter values and their sources are in model.toml.
 *
 * The composite body. The last half hose segment (mu L0 / 2) is lumped at the ball joint, which is a
 * point of the drogue, so the integrated rigid body is the drogue plus that point mass. Its CG lies on the
 * x_D axis between the drogue's CG and the joint, and its inertia about that CG adds the parallel-axis
 * terms of both masses. The outputs cg_x/y/z are the drogue's own CG, not the composite one.
 *
 * Integration: a communication step dt is split into n = ceil(dt/h - 1e-9) equal substeps of classical
 * RK4 (default) or semi-implicit Euler, the contact wrench held over the whole step, the quaternion
 * renormalized after each substep. The stiffest motion is the highest axial mode of the chain,
 * omega_max = 2 sqrt(EA/(mu L0^2)) (733 rad/s for N = 20: RK4 is stable to h = 3.8 ms, so the default
 * 0.5 ms has a margin of 7.6; for N = 60, 2200 rad/s, to 1.3 ms). initialize() warns when h is beyond 80 %
 * of the limit. The hose's transverse and the drogue's rotational modes (3..4 Hz) are far slower.
 *
 * Time is the glue's (integer nanoseconds); ModelState is plain data, so the glue's copy of it is a
 * complete FMU state for get/set/serialize.
 */
#include <math.h>

#include "hd_model.h"
#include "model_access.h"

#define RK4_LIMIT 2.78              /* omega h on the imaginary axis */
#define SIE_LIMIT 2.0

/* Everything that follows from the parameters, then the trim. Idempotent. */
static fmi2Status initialize(ModelState *s, ModelEnv *env) {
    double m_end, cx, omega_max, limit;
    fmi2Status st = fmi2OK, trimmed;
    int n = s->n_seg;
    if (n < 1 || n > HD_MAX_SEG) {
        model_log(env, fmi2Error, "n_seg = %d: the hose needs 1..%d segments", n, HD_MAX_SEG);
        return fmi2Error;
    }
    if (!(s->drogue_ixx > 0.0 && s->drogue_iyy > 0.0 && s->drogue_izz > 0.0)) {
        model_log(env, fmi2Error, "drogue inertia [%g, %g, %g] kg m^2 must be positive", s->drogue_ixx, s->drogue_iyy,
                  s->drogue_izz);
        return fmi2Error;
    }
    s->mu = s->mu_empty + (s->fuel_filled ? s->mu_fuel : 0.0);
    s->L0 = s->hose_length / n;
    s->node_mass = s->mu * s->L0;
    s->viscosity = hd_sutherland_viscosity(s->air_temperature);
    s->v_air[0] = s->airflow_on ? -s->airspeed : 0.0;
    s->v_air[1] = s->v_air[2] = 0.0;
    s->drogue_area = 0.25 * HD_PI * s->drogue_diameter * s->drogue_diameter;
    /* composite body: drogue + the last half segment at the joint, all on the x_D axis */
    m_end = 0.5 * s->node_mass;
    s->body_mass = s->drogue_mass + m_end;
    cx = (s->drogue_mass * s->cg_x + m_end * s->joint_x) / s->body_mass;
    s->off_org = -cx;
    s->off_joint = s->joint_x - cx;
    s->off_cg = s->cg_x - cx;
    s->off_cp = s->cp_x - cx;
    s->body_inertia[0] = s->drogue_ixx;
    s->body_inertia[1] = s->drogue_iyy + s->drogue_mass * s->off_cg * s->off_cg + m_end * s->off_joint * s->off_joint;
    s->body_inertia[2] = s->drogue_izz + s->drogue_mass * s->off_cg * s->off_cg + m_end * s->off_joint * s->off_joint;
    s->n_y = 6 * (n - 1) + HD_BODY_DOF;
    s->n_substeps = 0;

    omega_max = 2.0 * sqrt(s->ea / s->L0 / (n > 1 ? s->node_mass : s->body_mass));
    limit = s->integrator == HD_RK4 ? RK4_LIMIT : SIE_LIMIT;
    if (omega_max * s->h > 0.8 * limit) {
        model_log(env, fmi2Warning, "h = %g s is near or beyond the stability limit %.3g s of the %s integrator for "
                  "the highest axial hose mode (%.0f rad/s with EA = %g N, %d segments): lower h", s->h,
                  limit / omega_max, s->integrator == HD_RK4 ? "RK4" : "semi-implicit Euler", omega_max, s->ea, n);
        st = fmi2Warning;
    }
    trimmed = hd_trim(s, env);
    if (trimmed > fmi2Warning) return fmi2Error;
    return trimmed > st ? trimmed : st;
}

static void normalize_quaternion(ModelState *s, double *y) {
    double *q = y + hd_body_index(s) + 6;
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    q[0] /= n; q[1] /= n; q[2] /= n; q[3] /= n;
}

/* The contact wrench at tau after its derivatives were set (first-order hold) and, with a stiffness, at the
 * drogue pose of y (the master's stiffness coupling), into contact_f/m; a no-op while neither is set, so
 * held-wrench runs are the same to the bit. */
static int wrench_moves(const ModelState *s) {
    int c;
    for (c = 0; c < 3; ++c) {
        if (s->contact_f_rate[c] != 0.0 || s->contact_m_rate[c] != 0.0) return 1;
    }
    for (c = 0; c < 36; ++c) {
        if (s->contact_k[c] != 0.0) return 1;
    }
    return 0;
}

static int has_stiffness(const ModelState *s) {
    int c;
    for (c = 0; c < 36; ++c) {
        if (s->contact_k[c] != 0.0) return 1;
    }
    return 0;
}

/* The drogue frame's displacement from the reference pose, in the reference frame: dp, rotation vector. */
static void displacement_from_ref(const ModelState *s, const double *y, double dq[6]) {
    double R[3][3], r[3], v[3], d[3][3], cosang, ang, k;
    int i, j, m;
    hd_rotation(s, y, R);
    hd_body_point(s, y, s->off_org, r, v);
    for (i = 0; i < 3; ++i) {
        dq[i] = 0.0;
        for (m = 0; m < 3; ++m) dq[i] += s->ref_R[3 * m + i] * (r[m] - s->ref_r[m]);
        for (j = 0; j < 3; ++j) {
            d[i][j] = 0.0;
            for (m = 0; m < 3; ++m) d[i][j] += s->ref_R[3 * m + i] * R[m][j];
        }
    }
    cosang = 0.5 * (d[0][0] + d[1][1] + d[2][2] - 1.0);
    cosang = cosang > 1.0 ? 1.0 : (cosang < -1.0 ? -1.0 : cosang);
    ang = acos(cosang);
    k = ang < 1e-9 ? 0.5 : 0.5 * ang / sin(ang);
    dq[3] = k * (d[2][1] - d[1][2]);
    dq[4] = k * (d[0][2] - d[2][0]);
    dq[5] = k * (d[1][0] - d[0][1]);
}

static void stage_wrench(ModelState *s, int moving, double tau, const double *y) {
    double w[6], dq[6];
    int c, j;
    if (!moving) return;
    for (c = 0; c < 3; ++c) {
        w[c] = s->contact_f_set[c] + s->contact_f_rate[c] * tau;
        w[3 + c] = s->contact_m_set[c] + s->contact_m_rate[c] * tau;
    }
    if (has_stiffness(s)) {
        displacement_from_ref(s, y, dq);
        for (c = 0; c < 6; ++c) {
            for (j = 0; j < 6; ++j) w[c] -= s->contact_k[6 * c + j] * dq[j];
        }
    }
    for (c = 0; c < 3; ++c) {
        s->contact_f[c] = w[c];
        s->contact_m[c] = w[3 + c];
    }
}

static void rk4_substep(ModelState *s, double dt, int moving) {
    double k1[HD_MAX_Y], k2[HD_MAX_Y], k3[HD_MAX_Y], k4[HD_MAX_Y], yt[HD_MAX_Y];
    int i, n = s->n_y;
    double t0 = s->contact_tau;
    stage_wrench(s, moving, t0, s->y);
    hd_derivatives(s, s->y, k1);
    for (i = 0; i < n; ++i) yt[i] = s->y[i] + 0.5 * dt * k1[i];
    stage_wrench(s, moving, t0 + 0.5 * dt, yt);
    hd_derivatives(s, yt, k2);
    for (i = 0; i < n; ++i) yt[i] = s->y[i] + 0.5 * dt * k2[i];
    stage_wrench(s, moving, t0 + 0.5 * dt, yt);
    hd_derivatives(s, yt, k3);
    for (i = 0; i < n; ++i) yt[i] = s->y[i] + dt * k3[i];
    stage_wrench(s, moving, t0 + dt, yt);
    hd_derivatives(s, yt, k4);
    for (i = 0; i < n; ++i) s->y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    normalize_quaternion(s, s->y);
}

/* Semi-implicit Euler: velocities (and the angular velocity) first, then positions (and the attitude)
 * with the new velocities. */
static void semi_implicit_euler_substep(ModelState *s, double dt, int moving) {
    double k[HD_MAX_Y];
    double *y = s->y;
    int i, c, b = hd_body_index(s);
    stage_wrench(s, moving, s->contact_tau, y);
    hd_derivatives(s, y, k);
    for (i = 0; i < s->n_seg - 1; ++i) {
        for (c = 0; c < 3; ++c) {
            y[6 * i + 3 + c] += dt * k[6 * i + 3 + c];
            y[6 * i + c] += dt * y[6 * i + 3 + c];
        }
    }
    for (c = 0; c < 3; ++c) {
        y[b + 3 + c] += dt * k[b + 3 + c];
        y[b + c] += dt * y[b + 3 + c];
        y[b + 10 + c] += dt * k[b + 10 + c];
    }
    if (!s->end_pinned) {
        const double *w = y + b + 10;
        double q[4] = {y[b + 6], y[b + 7], y[b + 8], y[b + 9]};
        y[b + 6] += dt * -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]);
        y[b + 7] += dt * 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
        y[b + 8] += dt * 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]);
        y[b + 9] += dt * 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
    }
    normalize_quaternion(s, y);
}

static fmi2Status step(ModelState *s, double t, double dt, ModelEnv *env) {
    double sub;
    long i, n;
    int k, c, moving = wrench_moves(s);
    if (model_substeps(env, dt, s->h, &n, &sub) != fmi2OK) return fmi2Error;
    if (moving) {
        for (c = 0; c < 3; ++c) {
            s->contact_f_set[c] = s->contact_f[c];
            s->contact_m_set[c] = s->contact_m[c];
        }
    }
    for (i = 0; i < n; ++i) {
        if (s->integrator == HD_SEMI_IMPLICIT_EULER) {
            semi_implicit_euler_substep(s, sub, moving);
        } else {
            rk4_substep(s, sub, moving);
        }
        s->contact_tau += sub;
    }
    if (moving) { /* the inputs read back as set; the hold goes on from contact_tau */
        for (c = 0; c < 3; ++c) {
            s->contact_f[c] = s->contact_f_set[c];
            s->contact_m[c] = s->contact_m_set[c];
        }
    }
    model_count_substeps(&s->n_substeps, n);
    for (k = 0; k < s->n_y; ++k) {
        if (!isfinite(s->y[k])) {
            model_log(env, fmi2Discard, "the hose/drogue state became non-finite in the step from t = %.9g s (state "
                      "entry %d; contact force [%g, %g, %g] N, h = %g s): lower h or check the inputs", t, k,
                      s->contact_f[0], s->contact_f[1], s->contact_f[2], s->h);
            return fmi2Discard;
        }
    }
    return fmi2OK;
}

/* ---- outputs ---------------------------------------------------------------------------------------- */

static double pose_output(const ModelState *s, fmi2ValueReference vr) {
    double R[3][3], r[3], v[3];
    const double *q = s->y + hd_body_index(s) + 6;
    double qn = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    hd_rotation(s, s->y, R);
    switch (vr) {
    case VR_drogue_qw: return q[0] / qn;
    case VR_drogue_qx: return q[1] / qn;
    case VR_drogue_qy: return q[2] / qn;
    case VR_drogue_qz: return q[3] / qn;
    case VR_drogue_roll: return atan2(R[2][1], R[2][2]);
    case VR_drogue_pitch: return asin(fmax(-1.0, fmin(1.0, -R[2][0])));
    case VR_drogue_yaw: return atan2(R[1][0], R[0][0]);
    case VR_cg_x: case VR_cg_y: case VR_cg_z:
        hd_body_point(s, s->y, s->off_cg, r, v);
        return r[vr - VR_cg_x];
    case VR_bj_x: case VR_bj_y: case VR_bj_z:
        hd_node(s, s->y, s->n_seg, r, v);
        return r[vr - VR_bj_x];
    case VR_drogue_vx: case VR_drogue_vy: case VR_drogue_vz:
        hd_body_point(s, s->y, s->off_org, r, v);
        return v[vr - VR_drogue_vx];
    default: /* VR_drogue_x .. VR_drogue_z */
        hd_body_point(s, s->y, s->off_org, r, v);
        return r[vr - VR_drogue_x];
    }
}

/* The computed outputs (computed = true in model.toml); every other get and set is generated from the
 * fields model.toml names (model_access.h). */
static fmi2Status compute_real(const ModelState *s, fmi2ValueReference vr, double *value) {
    double r[3], v[3], drag[3];
    if (IN_ARRAY(vr, VR_hose_x, N_hose_x) || IN_ARRAY(vr, VR_hose_y, N_hose_y)
        || IN_ARRAY(vr, VR_hose_z, N_hose_z)) {
        int axis = IN_ARRAY(vr, VR_hose_x, N_hose_x) ? 0 : IN_ARRAY(vr, VR_hose_y, N_hose_y) ? 1 : 2;
        int node = (int)(vr - (axis == 0 ? VR_hose_x : axis == 1 ? VR_hose_y : VR_hose_z));
        hd_node(s, s->y, node < s->n_seg ? node : s->n_seg, r, v);
        *value = r[axis];
    } else if (IN_ARRAY(vr, VR_hose_tension, N_hose_tension)) {
        int j = (int)(vr - VR_hose_tension) + 1;
        *value = j <= s->n_seg ? hd_tension(s, s->y, j) : 0.0;
    } else if (vr >= VR_drogue_x && vr <= VR_bj_z) {
        *value = pose_output(s, vr);
    } else if (vr == VR_tension_drum) {
        *value = hd_tension(s, s->y, 1);
    } else if (vr == VR_tension_end) {
        *value = hd_tension(s, s->y, s->n_seg);
    } else if (vr == VR_drogue_drag) {
        hd_body_point(s, s->y, s->off_cp, r, v);
        hd_drogue_drag(s, v, drag);
        *value = v3_norm(drag);
    } else {
        return fmi2Error;
    }
    return fmi2OK;
}

/* fmi2SetRealInputDerivatives: first derivatives of the contact wrench, from now on. */
static fmi2Status set_real_derivative(ModelState *s, fmi2ValueReference vr, int order, double value, ModelEnv *env) {
    if (order != 1 || vr < VR_contact_fx || vr > VR_contact_mz) {
        model_log(env, fmi2Error, "only first derivatives of the contact wrench can be set (value reference %u, "
                  "order %d)", vr, order);
        return fmi2Error;
    }
    if (vr <= VR_contact_fz) {
        s->contact_f_rate[vr - VR_contact_fx] = value;
    } else {
        s->contact_m_rate[vr - VR_contact_mx] = value;
    }
    s->contact_tau = 0.0;
    { /* the stiffness acts from the drogue pose now */
        double R[3][3], v[3];
        int i, j;
        hd_rotation(s, s->y, R);
        hd_body_point(s, s->y, s->off_org, s->ref_r, v);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) s->ref_R[3 * i + j] = R[i][j];
        }
    }
    return fmi2OK;
}

/* the physics above, the generated accessors (model_access.h) and the input derivatives */
const ModelDef MODEL_DEF = {.state_size = sizeof(ModelState), .initialize = initialize, .step = step,
                            MODEL_ACCESSORS, .set_real_derivative = set_real_derivative};
