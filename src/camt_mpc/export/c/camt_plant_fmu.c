/*
 * camt_plant_fmu.c -- the drivetrain plant (2)-(3) of camt-mpc as an FMI 2.0 co-simulation
 * FMU, so that the closed loop with the controller FMU runs in any FMI master. The equations
 * are those of camt_mpc.model.plant.plant_rhs, integrated by the hybrid loop's RK4 with the
 * scenario's step CAMT_PLANT_DT_S and the true plant's road (piecewise-constant segments, the
 * segment in force at mid-step, as camt_mpc.sim.engine.road_tables); T_m held over the step.
 *
 * fmi2DoStep(tc, h): h an integer multiple of CAMT_PLANT_DT_S. One instance per process
 * (static memory). Value references: Real 0 T_m (input, N.m); 1 omega_m, 2 omega_w (rad/s),
 * 3 phi (rad) (outputs); 4 dt_s (constant); 5 omega_m0, 6 omega_w0, 7 phi0 (parameters).
 */
#include <math.h>
#include <string.h>
#include "camt_plant_data.h"
#include "fmi2Functions.h"

typedef enum { S_NONE, S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED } plant_state_t;

static struct {
    plant_state_t state;
    char name[64];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    double T_m, z[3], z0[3];
    long n;                                  /* RK4 steps since the start */
} g;

static fmi2Status fail(const char *fn, const char *what)
{
    if (g.logger != NULL)
        g.logger(g.env, g.name, fmi2Error, "logStatusError", "%s: %s", fn, what);
    return fmi2Error;
}

static int valid(fmi2Component c) { return c != NULL && c == (fmi2Component)&g && g.state; }

/* Eq. (2): the same expression order as plant_rhs. */
static void rhs(const double *z, double T_m, double k_a, double w_load, double *d)
{
    double T_f = camt_pl_c_f * (z[0] / camt_pl_i - z[1]) + camt_pl_k_f * z[2];
    double T_road = k_a * z[1] * fabs(z[1]) + w_load;
    d[0] = (T_m - T_f / camt_pl_i - camt_pl_c_m * z[0]) / camt_pl_J_mg;
    d[1] = (T_f - T_road) / camt_pl_J_v;
    d[2] = z[0] / camt_pl_i - z[1];
}

static void rk4_step(void)
{
    const double h = CAMT_PLANT_DT_S, tm = (double)g.n * h + 0.5 * h;
    double k1[3], k2[3], k3[3], k4[3], s[3];
    int seg = 0, j;
    while (seg + 1 < CAMT_PLANT_NSEG && camt_pl_seg_start[seg + 1] <= tm) ++seg;
    rhs(g.z, g.T_m, camt_pl_k_a[seg], camt_pl_w_load[seg], k1);
    for (j = 0; j < 3; ++j) s[j] = g.z[j] + 0.5 * h * k1[j];
    rhs(s, g.T_m, camt_pl_k_a[seg], camt_pl_w_load[seg], k2);
    for (j = 0; j < 3; ++j) s[j] = g.z[j] + 0.5 * h * k2[j];
    rhs(s, g.T_m, camt_pl_k_a[seg], camt_pl_w_load[seg], k3);
    for (j = 0; j < 3; ++j) s[j] = g.z[j] + h * k3[j];
    rhs(s, g.T_m, camt_pl_k_a[seg], camt_pl_w_load[seg], k4);
    for (j = 0; j < 3; ++j)
        g.z[j] = g.z[j] + (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    ++g.n;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)on;
    (void)n;
    (void)cat;
    return valid(c) ? fmi2OK : fmi2Error;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String loc, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *why = NULL;
    (void)loc;
    (void)visible;
    (void)loggingOn;
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') why = "instanceName is empty";
    else if (fmuType != fmi2CoSimulation) why = "only fmi2CoSimulation is supported";
    else if (fmuGUID == NULL || strcmp(fmuGUID, CAMT_PLANT_GUID) != 0) why = "wrong fmuGUID";
    else if (g.state != S_NONE) why = "an instance already exists (one per process)";
    if (why != NULL) {
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "",
                          fmi2Error, "logStatusError", "fmi2Instantiate: %s", why);
        return NULL;
    }
    memset(&g, 0, sizeof(g));
    strncpy(g.name, instanceName, sizeof(g.name) - 1);
    g.logger = functions->logger;
    g.env = functions->componentEnvironment;
    memcpy(g.z0, camt_pl_z0, sizeof(g.z0));
    memcpy(g.z, g.z0, sizeof(g.z));
    g.state = S_INSTANTIATED;
    return (fmi2Component)&g;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == (fmi2Component)&g) g.state = S_NONE;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean sd, fmi2Real t1)
{
    (void)td;
    (void)tol;
    (void)sd;
    (void)t1;
    if (!valid(c)) return fmi2Error;
    return t0 == 0.0 ? fmi2OK : fail("fmi2SetupExperiment", "startTime must be 0 (road table)");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    if (!valid(c) || g.state != S_INSTANTIATED) return fmi2Error;
    g.state = S_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    if (!valid(c) || g.state != S_INIT) return fmi2Error;
    memcpy(g.z, g.z0, sizeof(g.z));
    g.n = 0;
    g.state = S_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (!valid(c)) return fmi2Error;
    g.state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (!valid(c)) return fmi2Error;
    memcpy(g.z0, camt_pl_z0, sizeof(g.z0));
    memcpy(g.z, g.z0, sizeof(g.z));
    g.T_m = 0.0;
    g.n = 0;
    g.state = S_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    if (!valid(c)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == 0) value[i] = g.T_m;
        else if (vr[i] <= 3) value[i] = g.z[vr[i] - 1];
        else if (vr[i] == 4) value[i] = CAMT_PLANT_DT_S;
        else if (vr[i] <= 7) value[i] = g.z0[vr[i] - 5];
        else return fail("fmi2GetReal", "unknown value reference");
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    if (!valid(c)) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (!isfinite(value[i])) return fail("fmi2SetReal", "values must be finite");
        if (vr[i] == 0) {
            g.T_m = value[i];
        } else if (vr[i] >= 5 && vr[i] <= 7 && (g.state == S_INSTANTIATED || g.state == S_INIT)) {
            g.z0[vr[i] - 5] = value[i];
        } else {
            return fail("fmi2SetReal", "only T_m and (before initialisation) z0 can be set");
        }
    }
    return fmi2OK;
}

#define NO_VARS(fn, T, Q)                                                                    \
    fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, Q T value[])  \
    {                                                                                        \
        (void)vr;                                                                            \
        (void)value;                                                                         \
        if (!valid(c)) return fmi2Error;                                                     \
        return nvr == 0 ? fmi2OK : fail(#fn, "no such variables");                           \
    }
NO_VARS(fmi2GetInteger, fmi2Integer, )
NO_VARS(fmi2SetInteger, fmi2Integer, const)
NO_VARS(fmi2GetBoolean, fmi2Boolean, )
NO_VARS(fmi2SetBoolean, fmi2Boolean, const)
NO_VARS(fmi2GetString, fmi2String, )
NO_VARS(fmi2SetString, fmi2String, const)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real tc, fmi2Real h, fmi2Boolean noPrior)
{
    double steps = h / CAMT_PLANT_DT_S;
    long k, ns = (long)floor(steps + 0.5);
    (void)noPrior;
    if (!valid(c) || g.state != S_STEP) return fail("fmi2DoStep", "not initialised");
    if (ns < 1 || !(fabs(steps - (double)ns) <= 1e-9 * steps))
        return fail("fmi2DoStep", "the communication step must be a multiple of dt_s");
    if (!(fabs(tc - (double)g.n * CAMT_PLANT_DT_S) <= 1e-9 * (1.0 + fabs(tc))))
        return fail("fmi2DoStep", "currentCommunicationPoint is not the end of the last step");
    for (k = 0; k < ns; ++k) rk4_step();
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{
    if (!valid(c) || s != fmi2LastSuccessfulTime || v == NULL) return fmi2Discard;
    *v = (double)g.n * CAMT_PLANT_DT_S;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{
    (void)c;
    (void)s;
    (void)v;
    return fmi2Discard;
}

/* Not supported (declared false in the model description). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return fail(c ? "fmi2GetFMUstate" : "", "not supported");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    return fail(c ? "fmi2SetFMUstate" : "", "not supported");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return fail(c ? "fmi2FreeFMUstate" : "", "not supported");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void)s;
    (void)n;
    return fail(c ? "fmi2SerializedFMUstateSize" : "", "not supported");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)s;
    (void)b;
    (void)n;
    return fail(c ? "fmi2SerializeFMUstate" : "", "not supported");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    (void)b;
    (void)n;
    (void)s;
    return fail(c ? "fmi2DeSerializeFMUstate" : "", "not supported");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vu[],
                                        size_t nu, const fmi2ValueReference vk[], size_t nk,
                                        const fmi2Real dvk[], fmi2Real dvu[])
{
    (void)vu;
    (void)nu;
    (void)vk;
    (void)nk;
    (void)dvk;
    (void)dvu;
    return fail(c ? "fmi2GetDirectionalDerivative" : "", "not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(c ? "fmi2SetRealInputDerivatives" : "", "not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return fail(c ? "fmi2GetRealOutputDerivatives" : "", "not supported");
}
