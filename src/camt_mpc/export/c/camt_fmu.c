/*
 * camt_fmu.c -- FMI 2.0 co-simulation wrapper of the exported ECU step camt_step()
 * (camt_ctrl.c). One instance per process (static memory, no allocation: the model
 * description says canBeInstantiatedOnlyOncePerProcess="true"); a second fmi2Instantiate
 * while the first lives returns NULL.
 *
 * Timing: fmi2DoStep(tc, h) requires h = CAMT_T_S (the controller period; the model
 * description says canHandleVariableCommunicationStepSize="false"). It calls camt_step once
 * with the inputs set at tc; the outputs it leaves are the command the ECU issued at tc and
 * holds over [tc, tc + h) -- a master that applies them over the next interval instead adds
 * one period of delay.
 *
 * Value references (camt_fmu_id.h generated with the model description):
 *   Real    0 omega_w (input, rad/s)  1 omega_w_ref (input, rad/s)  2 accel_ref (rad/s2)
 *           3 T_m  4 u  5 T_m_ref (outputs, N.m)  6 gamma  7 gamma_min  8 max_violation
 *           9 flops (outputs)  10 T_s  11 dt_s (s)  12 u_max (N.m) (constants)
 *           16 + i xhat[i + 1] (outputs)   32 + i xhat0[i + 1] (parameters)
 *   Integer 0 status  1 branch  2 attempts  3 newton_steps  4 samples  5 fallbacks
 *           6 bad_inputs (outputs)
 * Logging: the callback, categories logStatusError (always), logStatusWarning (bad input,
 * fallback, F(-1) failure) and logAll (every sample), the latter two when debug logging is on.
 */
#include <math.h>
#include <string.h>
#include "camt_mpc.h"
#include "camt_fmu_id.h"
#include "fmi2Functions.h"

#define VR_XHAT 16
#define VR_XHAT0 32
#define N_INT 7
#if CAMT_N > VR_XHAT0 - VR_XHAT
#error "the value references of xhat assume CAMT_N <= 16"
#endif

#define LOG_ERROR 1u
#define LOG_WARNING 2u
#define LOG_ALL 4u

typedef enum { S_NONE, S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR } fmu_state_t;

static struct {
    fmu_state_t state;
    char name[64];
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    unsigned log_mask;
    double in[3];               /* omega_w, omega_w_ref, accel_ref */
    double xhat0[CAMT_N];
    double time;
    camt_output_t out;
    camt_info_t info;
    int ints[N_INT];            /* status, branch, attempts, newton, samples, fallbacks, bad */
} g;

static const char *category_name(unsigned cat)
{
    return cat == LOG_ERROR ? "logStatusError" : cat == LOG_WARNING ? "logStatusWarning"
                                                                    : "logAll";
}

/* The logger is called for errors always, for the other categories when enabled. */
#define LOG(cat, st, ...)                                                                    \
    do {                                                                                     \
        if (g.logger != NULL && ((cat) == LOG_ERROR || (g.log_mask & (cat))))                \
            g.logger(g.env, g.name, (st), category_name(cat), __VA_ARGS__);                  \
    } while (0)

static int valid(fmi2Component c, const char *fn)
{
    if (c == NULL || c != (fmi2Component)&g || g.state == S_NONE) return 0;
    if (g.state == S_ERROR) {
        LOG(LOG_ERROR, fmi2Error, "%s: the instance is in the error state", fn);
        return 0;
    }
    return 1;
}

static fmi2Status fail(const char *fn, const char *what)
{
    LOG(LOG_ERROR, fmi2Error, "%s: %s", fn, what);
    return fmi2Error;
}

static void set_defaults(void)
{
    memcpy(g.xhat0, camt_xhat0, sizeof(g.xhat0));
    g.in[0] = CAMT_FMU_OMEGA_W_START;
    g.in[1] = camt_ref0;
    g.in[2] = 0.0;
    g.time = 0.0;
    memset(&g.out, 0, sizeof(g.out));
    memset(&g.info, 0, sizeof(g.info));
    g.info.branch = -1;
        memset(g.ints, 0, sizeof(g.ints));
    g.ints[0] = CAMT_NOT_INITIALISED;
    g.ints[1] = -1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    size_t i;
    if (!valid(c, "fmi2SetDebugLogging")) return fmi2Error;
    if (!loggingOn) { g.log_mask = 0; return fmi2OK; }
    if (nCategories == 0) { g.log_mask = LOG_WARNING | LOG_ALL; return fmi2OK; }
    for (i = 0; i < nCategories; ++i) {
        if (categories == NULL || categories[i] == NULL) return fail("fmi2SetDebugLogging",
                                                                     "NULL category");
        if (strcmp(categories[i], "logStatusWarning") == 0) g.log_mask |= LOG_WARNING;
        else if (strcmp(categories[i], "logAll") == 0) g.log_mask |= LOG_ALL;
        else if (strcmp(categories[i], "logStatusError") != 0)
            return fail("fmi2SetDebugLogging", "unknown log category");
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    const char *why = NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;   /* nobody to tell */
    if (instanceName == NULL || instanceName[0] == '\0') why = "instanceName is empty";
    else if (fmuType != fmi2CoSimulation) why = "only fmi2CoSimulation is supported";
    else if (fmuGUID == NULL || strcmp(fmuGUID, CAMT_FMU_GUID) != 0)
        why = "fmuGUID does not match the model description's guid " CAMT_FMU_GUID;
    else if (g.state != S_NONE)
        why = "an instance already exists (static memory: one instance per process)";
    if (why != NULL) {
        functions->logger(functions->componentEnvironment,
                          instanceName != NULL ? instanceName : "", fmi2Error,
                          "logStatusError", "fmi2Instantiate: %s", why);
        return NULL;
    }
    memset(&g, 0, sizeof(g));
    strncpy(g.name, instanceName, sizeof(g.name) - 1);
    g.logger = functions->logger;
    g.env = functions->componentEnvironment;
    g.log_mask = loggingOn ? (LOG_WARNING | LOG_ALL) : 0u;
    set_defaults();
    g.state = S_INSTANTIATED;
    return (fmi2Component)&g;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == (fmi2Component)&g) g.state = S_NONE;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!valid(c, "fmi2SetupExperiment")) return fmi2Error;
    if (g.state != S_INSTANTIATED) return fail("fmi2SetupExperiment", "not after instantiate");
    if (!isfinite(startTime)) return fail("fmi2SetupExperiment", "startTime is not finite");
    g.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    if (!valid(c, "fmi2EnterInitializationMode")) return fmi2Error;
    if (g.state != S_INSTANTIATED)
        return fail("fmi2EnterInitializationMode", "not after instantiate");
    g.state = S_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    int st;
    if (!valid(c, "fmi2ExitInitializationMode")) return fmi2Error;
    if (g.state != S_INIT) return fail("fmi2ExitInitializationMode", "not in initialization");
    st = camt_init();               /* F(-1), then the ECU state of camt_reset */
    if (st & CAMT_FALLBACK)
        LOG(LOG_WARNING, fmi2Warning, "camt_init: F(-1) not verified, F(-1) = 0 (status %d)",
            st);
    if (camt_set_estimate(g.xhat0) != CAMT_OK)
        return fail("fmi2ExitInitializationMode", "xhat0 is not finite");
    g.state = S_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    if (!valid(c, "fmi2Terminate")) return fmi2Error;
    g.state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c != (fmi2Component)&g || g.state == S_NONE) return fmi2Error;
    camt_reset();
    set_defaults();
    g.state = S_INSTANTIATED;
    return fmi2OK;
}

static double real_value(fmi2ValueReference vr, int *ok)
{
    *ok = 1;
    if (vr <= 2) return g.in[vr];
    switch (vr) {
    case 3: return g.out.T_m;
    case 4: return g.out.u;
    case 5: return g.out.T_m_ref;
    case 6: return g.info.gamma;
    case 7: return g.info.gamma_min;
    case 8: return g.info.max_violation;
    case 9: return g.info.flops;
    case 10: return CAMT_T_S;
    case 11: return CAMT_DT_S;
    case 12: return camt_u_max[0];
    default: break;
    }
    if (vr >= VR_XHAT && vr < VR_XHAT + CAMT_N) return g.out.xhat[vr - VR_XHAT];
    if (vr >= VR_XHAT0 && vr < VR_XHAT0 + CAMT_N) return g.xhat0[vr - VR_XHAT0];
    *ok = 0;
    return 0.0;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    size_t i;
    int ok;
    if (!valid(c, "fmi2GetReal")) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fail("fmi2GetReal", "NULL array");
    for (i = 0; i < nvr; ++i) {
        value[i] = real_value(vr[i], &ok);
        if (!ok) return fail("fmi2GetReal", "unknown Real value reference");
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    size_t i;
    if (!valid(c, "fmi2SetReal")) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fail("fmi2SetReal", "NULL array");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        if (r <= 2) {                /* inputs: any double; camt_step flags bad values */
            g.in[r] = value[i];
        } else if (r >= VR_XHAT0 && r < VR_XHAT0 + CAMT_N) {
            if (g.state != S_INSTANTIATED && g.state != S_INIT)
                return fail("fmi2SetReal", "xhat0 is fixed after initialization");
            if (!isfinite(value[i])) return fail("fmi2SetReal", "xhat0 must be finite");
            g.xhat0[r - VR_XHAT0] = value[i];
        } else {
            return fail("fmi2SetReal", "only the inputs and xhat0 can be set");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    size_t i;
    if (!valid(c, "fmi2GetInteger")) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fail("fmi2GetInteger", "NULL array");
    for (i = 0; i < nvr; ++i) {
        if (vr[i] >= N_INT) return fail("fmi2GetInteger", "unknown Integer value reference");
        value[i] = g.ints[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    (void)vr;
    (void)value;
    if (!valid(c, "fmi2SetInteger")) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail("fmi2SetInteger", "the Integer variables are outputs");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    if (!valid(c, "fmi2GetBoolean")) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail("fmi2GetBoolean", "there are no Boolean variables");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    if (!valid(c, "fmi2SetBoolean")) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail("fmi2SetBoolean", "there are no Boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr;
    (void)value;
    if (!valid(c, "fmi2GetString")) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail("fmi2GetString", "there are no String variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr;
    (void)value;
    if (!valid(c, "fmi2SetString")) return fmi2Error;
    return nvr == 0 ? fmi2OK : fail("fmi2SetString", "there are no String variables");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    camt_input_t in;
    int st;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!valid(c, "fmi2DoStep")) return fmi2Error;
    if (g.state != S_STEP) return fail("fmi2DoStep", "not initialised (or terminated)");
    if (!(fabs(communicationStepSize - CAMT_T_S) <= 1e-9 * CAMT_T_S)) {
        LOG(LOG_ERROR, fmi2Error, "fmi2DoStep: communicationStepSize = %.17g s, the controller "
            "period is T = %.17g s (fixed)", communicationStepSize, (double)CAMT_T_S);
        return fmi2Error;
    }
    if (g.ints[4] > 0 && !(fabs(currentCommunicationPoint - g.time) <= 1e-9 * CAMT_T_S))
        LOG(LOG_WARNING, fmi2Warning, "fmi2DoStep: currentCommunicationPoint = %.17g s, the "
            "previous step ended at %.17g s (the controller does not know the gap)",
            currentCommunicationPoint, g.time);
    in.omega_w = g.in[0];
    in.omega_w_ref = g.in[1];
    in.accel_ref = g.in[2];
    st = camt_step(&in, &g.out, &g.info);
    g.ints[0] = st;
    g.ints[1] = g.info.branch;
    g.ints[2] = g.info.attempts;
    g.ints[3] = g.info.newton_min + g.info.newton_centre;
    g.ints[4] += 1;
    if (st & CAMT_FALLBACK) g.ints[5] += 1;
    if (st & (CAMT_BAD_MEASUREMENT | CAMT_BAD_REFERENCE)) g.ints[6] += 1;
    g.time = currentCommunicationPoint + communicationStepSize;
    LOG(LOG_ALL, fmi2OK, "t = %.6g s: T_m = %.9g N.m, status %d", currentCommunicationPoint,
        g.out.T_m, st);
    if (st & (CAMT_BAD_MEASUREMENT | CAMT_BAD_REFERENCE | CAMT_FALLBACK)) {
        LOG(LOG_WARNING, fmi2Warning, "t = %.6g s: status %d (omega_w = %g, omega_w_ref = %g, "
            "accel_ref = %g): T_m = %.9g N.m", currentCommunicationPoint, st, in.omega_w,
            in.omega_w_ref, in.accel_ref, g.out.T_m);
        return fmi2Warning;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    if (!valid(c, "fmi2CancelStep")) return fmi2Error;
    return fail("fmi2CancelStep", "fmi2DoStep is synchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    if (!valid(c, "fmi2GetStatus")) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (!valid(c, "fmi2GetRealStatus")) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = g.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    if (!valid(c, "fmi2GetIntegerStatus")) return fmi2Error;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    if (!valid(c, "fmi2GetBooleanStatus")) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    if (!valid(c, "fmi2GetStringStatus")) return fmi2Error;
    return fmi2Discard;
}

/* Not supported (canGetAndSetFMUstate, providesDirectionalDerivative,
 * canInterpolateInputs and maxOutputDerivativeOrder are false/0 in the model description). */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    if (!valid(c, "fmi2GetFMUstate")) return fmi2Error;
    return fail("fmi2GetFMUstate", "not supported");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    if (!valid(c, "fmi2SetFMUstate")) return fmi2Error;
    return fail("fmi2SetFMUstate", "not supported");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    if (!valid(c, "fmi2FreeFMUstate")) return fmi2Error;
    return fail("fmi2FreeFMUstate", "not supported");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    (void)s;
    (void)size;
    if (!valid(c, "fmi2SerializedFMUstateSize")) return fmi2Error;
    return fail("fmi2SerializedFMUstateSize", "not supported");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)s;
    (void)b;
    (void)n;
    if (!valid(c, "fmi2SerializeFMUstate")) return fmi2Error;
    return fail("fmi2SerializeFMUstate", "not supported");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    (void)b;
    (void)n;
    (void)s;
    if (!valid(c, "fmi2DeSerializeFMUstate")) return fmi2Error;
    return fail("fmi2DeSerializeFMUstate", "not supported");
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
    if (!valid(c, "fmi2GetDirectionalDerivative")) return fmi2Error;
    return fail("fmi2GetDirectionalDerivative", "not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!valid(c, "fmi2SetRealInputDerivatives")) return fmi2Error;
    return fail("fmi2SetRealInputDerivatives", "not supported (canInterpolateInputs false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    if (!valid(c, "fmi2GetRealOutputDerivatives")) return fmi2Error;
    return fail("fmi2GetRealOutputDerivatives", "not supported (maxOutputDerivativeOrder 0)");
}
