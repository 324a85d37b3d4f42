/*
 * Dynamic single-track model: the lateral and yaw dynamics of a car at constant speed v,
 * with tyre forces that saturate with the friction coefficient mu.
 *
 * States: position (x, y) of the centre of gravity, yaw angle psi (output as "theta", the
 * heading the controllers and the map use), slip angle beta at the centre of gravity and
 * yaw rate r. Input: front wheel angle delta (held over each step). Small-angle single-track
 * equations (as commonroad-vehicle-models' single-track model), static axle loads:
 *
 *     alpha_f = delta - beta - lf r / v          alpha_r = lr r / v - beta
 *     Fz_f = m g lr / (lf + lr)                  Fz_r = m g lf / (lf + lr)
 *     F_i = mu Fz_i sin(C atan(B a - E (B a - atan(B a)))),  a = alpha_i   (simplified Pacejka)
 *     dx/dt = v cos(psi + beta)      dy/dt = v sin(psi + beta)      dpsi/dt = r
 *     dbeta/dt = (F_f + F_r) / (m v) - r          dr/dt = (lf F_f - lr F_r) / Iz
 *     ay = (F_f + F_r) / m   (lateral acceleration, normal to the velocity)
 *
 * Below v_kinematic (low speed or reversing, where 1/v makes the tyre equations stiff or
 * meaningless) the model is the kinematic single-track model about the centre of gravity:
 * beta = atan(lr / (lf + lr) tan(delta)), r = v cos(beta) tan(delta) / (lf + lr), ay = v r.
 * v is a fixed parameter, so a run is in one branch throughout. Why 1 m/s by default: the
 * tyre terms decay at about B C mu g / v (205 / v 1/s for the default car at mu = 1), and
 * RK4 is stable only while that times the substep stays below 2.78, i.e. v > 74 m/s times
 * the integration step: 0.07 m/s at 1 ms, so v_kinematic = 1 m/s leaves a wide margin.
 *
 * Integration (shared with the Python twin, models/dynamic_single_track/twin.py, which must
 * stay identical operation by operation): a communication step dt is split into
 * n = ceil(dt / integration_step - 1e-9) equal substeps of dt / n, each one classic RK4
 * step with delta held constant (zero-order hold). The same rule as the kinematic bicycle.
 */
#ifndef TESTBENCH_DYNAMIC_SINGLE_TRACK_MODEL_H
#define TESTBENCH_DYNAMIC_SINGLE_TRACK_MODEL_H

#define MODEL_IDENTIFIER "dynamic_single_track"
/* Must equal the guid / instantiationToken of both modelDescription files. */
#define MODEL_TOKEN "{faa40bc2-b4f8-47a1-97c0-157c44ae72e3}"


typedef enum {
    VR_TIME = 0,
    VR_X = 1,
    VR_Y = 2,
    VR_THETA = 3, /* the yaw angle psi */
    VR_BETA = 4,
    VR_R = 5,
    VR_AY = 6,
    VR_DELTA = 7,
    VR_V = 8,
    VR_M = 9,
    VR_IZ = 10,
    VR_LF = 11,
    VR_LR = 12,
    VR_B = 13,
    VR_C = 14,
    VR_E = 15,
    VR_MU = 16,
    VR_G = 17,
    VR_X0 = 18,
    VR_Y0 = 19,
    VR_PSI0 = 20,
    VR_V_KINEMATIC = 21,
    VR_INTEGRATION_STEP = 22,
    VR_FAIL_AT_TIME = 23,
    VR_COUNT = 24
} ValueReference;

#include "model_api.h"

#endif
