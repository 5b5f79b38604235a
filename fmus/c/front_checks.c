/*
 * front_checks.c: the checks of arguments of the front's core (front.c): value
 * references and their types, causality and variability of what is set (in
 * the instance's state), values against their constraints (the twins of
 * fmus/common/variables.py), instance names and tokens; and the getters and
 * setters, which make them before the back end sees anything.  A check that
 * fails says why in one line for hv_refuse (core.h).
 */

#include <stdio.h>
#include <string.h>

#include "core.h"
#include "front.h"
#include "front_internal.h"

#define HV_DBL_MIN 2.2250738585072014e-308 /* DBL_MIN: the declared min of a Real "> 0" (variables.py) */

/* ---- checks of arguments --------------------------------------------------- */

int hv_valid_utf8(const char *text)
{
    const unsigned char *p = (const unsigned char *)text;

    while (*p) {
        unsigned c = *p++;
        int more;
        unsigned code, minimum;

        if (c < 0x80)
            continue;
        if ((c & 0xE0) == 0xC0) { more = 1; code = c & 0x1F; minimum = 0x80; }
        else if ((c & 0xF0) == 0xE0) { more = 2; code = c & 0x0F; minimum = 0x800; }
        else if ((c & 0xF8) == 0xF0) { more = 3; code = c & 0x07; minimum = 0x10000; }
        else return 0;
        while (more-- > 0) {
            if ((*p & 0xC0) != 0x80)
                return 0;
            code = (code << 6) | (*p++ & 0x3F);
        }
        if (code < minimum || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF))
            return 0;
    }
    return 1;
}

int hv_finite_number(double x) { return x == x && x <= 1.7976931348623157e308 && x >= -1.7976931348623157e308; }

static const char *causality_name(HvCausality causality)
{
    switch (causality) {
    case HV_PARAMETER: return "a parameter";
    case HV_INPUT: return "an input";
    case HV_OUTPUT: return "an output";
    default: return "a local variable";
    }
}

/* FMI 3.0's independent variable, value reference n_variables (front.h). */
static const HvVariable time_variable = { "time", "s", HV_REAL, HV_LOCAL, HV_CHECK_NONE, NULL, 0.0, NULL, 0 };

static int is_time(const HvInstance *s, HvValueReference vr)
{
    return s->api->version == 3 && vr == hv_model_info.n_variables;
}

/* The variable behind vr if it exists and has the given type, else NULL and the reason. */
static const HvVariable *variable_of(const HvInstance *s, HvValueReference vr, HvType type, char *why, size_t size)
{
    const HvVariable *v;

    if (is_time(s, vr))
        v = &time_variable;
    else if (vr >= hv_model_info.n_variables) {
        snprintf(why, size, "unknown value reference %u", (unsigned)vr);
        return NULL;
    } else
        v = &hv_model_info.variables[vr];
    if (v->type != type) {
        snprintf(why, size, "value reference %u is %s, %s, not %s", (unsigned)vr, v->name,
                 s->api->type_names[v->type], s->api->type_names[type]);
        return NULL;
    }
    return v;
}

static int is_state(HvValueReference vr)
{
    size_t k;

    for (k = 0; k < hv_model_info.n_states; k++)
        if (hv_model_info.states[k] == vr)
            return 1;
    return 0;
}

/* Whether a continuous state may be set with fmi*SetReal/fmi3SetFloat64 in the instance's state.
   FMI 3.0.2 section 3.2.1, Continuous-Time Mode, fmi3Set{VariableType}: "Only for variables with
   causality = input and variability = continuous, and continuous-time states"; section 2.3.5, Event Mode:
   "... and -- in Model Exchange only -- continuous-time states with reinit = false" (none declares reinit).
   FMI 2.0.1+ section 3.2.3, fmi2SetReal in Continuous-Time Mode, condition 5: "for a continuous-time state
   variable"; in Event Mode (condition 4) inputs and tunable parameters only. */
static int state_settable(const HvInstance *s)
{
    return s->type == HV_MODEL_EXCHANGE
           && (s->state == HV_CONTINUOUS_TIME_MODE || (s->api->version == 3 && s->state == HV_EVENT_MODE));
}

/* Whether v (value reference vr) may be set in state s (FMI 2.0 section 2.2.7, FMI 3.0 sections 2.3 and 3.2):
   parameters and inputs before the end of the initialization, afterwards inputs only (no parameter is
   tunable), in continuous-time mode only continuous inputs (the layer's table); Model Exchange's continuous
   states where state_settable allows them. */
static int settable(const HvInstance *s, HvValueReference vr, const HvVariable *v, char *why, size_t size)
{
    if (v == &time_variable) {
        snprintf(why, size, "time is the independent variable and cannot be set");
        return 0;
    }
    if (s->type == HV_MODEL_EXCHANGE && is_state(vr)) {
        if (state_settable(s))
            return 1;
        snprintf(why, size, "%s is a continuous state and cannot be set in state '%s'", v->name,
                 hv_state_name(s, s->state));
        return 0;
    }
    if (v->causality == HV_OUTPUT || v->causality == HV_LOCAL) {
        snprintf(why, size, "%s is %s and cannot be set", v->name, causality_name(v->causality));
        return 0;
    }
    if (v->causality == HV_PARAMETER && !(s->state & (HV_INSTANTIATED | HV_INITIALIZATION_MODE))) {
        snprintf(why, size, "%s is a fixed parameter and cannot be set in state '%s'", v->name,
                 hv_state_name(s, s->state));
        return 0;
    }
    return 1;
}

/* Why a value may not be given to v (the twin of variables.py value_error), or 0. */
static int value_refused(const HvVariable *v, HvType type, const void *values, size_t i, char *why, size_t size)
{
    char number[40];
    const char *unit_space = v->unit[0] ? " " : "";

    if (type == HV_REAL) {
        double x = ((const double *)values)[i];
        if (!hv_finite_number(x)) {
            snprintf(why, size, "%s = %s is not finite", v->name, hv_short_real(x, number, sizeof number));
            return 1;
        }
        if ((v->check == HV_CHECK_POSITIVE && !(x > 0.0)) || (v->check == HV_CHECK_NONNEGATIVE && !(x >= 0.0))) {
            snprintf(why, size, "%s = %s%s%s must be %s", v->name, hv_short_real(x, number, sizeof number),
                     unit_space, v->unit, v->check == HV_CHECK_POSITIVE ? "> 0" : ">= 0");
            return 1;
        }
        if (v->check == HV_CHECK_POSITIVE && x < HV_DBL_MIN) { /* the declared min: no subnormal */
            char smallest[40];
            snprintf(why, size, "%s = %s%s%s must be at least %s, the smallest normal double", v->name,
                     hv_short_real(x, number, sizeof number), unit_space, v->unit,
                     hv_short_real(HV_DBL_MIN, smallest, sizeof smallest));
            return 1;
        }
    } else if (type == HV_INTEGER) {
        HvInteger x = ((const HvInteger *)values)[i];
        if (v->check == HV_CHECK_CHOICE) { /* codes 1..n of the labels */
            size_t n = 0, k, used;
            while (v->choices[n] != NULL)
                n++;
            if (x >= 1 && (size_t)x <= n)
                return 0;
            used = (size_t)snprintf(why, size, "%s = %d must be ", v->name, (int)x);
            for (k = 0; k < n && used < size; k++)
                used += (size_t)snprintf(why + used, size - used, "%s%lu (%s)", k == 0 ? "" : k + 1 == n ? " or " : ", ",
                                         (unsigned long)(k + 1), v->choices[k]);
            return 1;
        }
        if ((v->check == HV_CHECK_POSITIVE && !(x > 0)) || (v->check == HV_CHECK_NONNEGATIVE && !(x >= 0))) {
            snprintf(why, size, "%s = %d must be %s", v->name, (int)x,
                     v->check == HV_CHECK_POSITIVE ? "> 0" : ">= 0");
            return 1;
        }
    } else if (type == HV_STRING) {
        const char *x = ((const char *const *)values)[i];
        if (x == NULL) {
            snprintf(why, size, "%s: the string is NULL", v->name);
            return 1;
        }
        if (!hv_valid_utf8(x)) {
            snprintf(why, size, "%s: the string is not valid UTF-8", v->name);
            return 1;
        }
        if (v->check == HV_CHECK_CHOICE) {
            const char *const *choice;
            size_t n;
            for (choice = v->choices; *choice != NULL; choice++)
                if (strcmp(*choice, x) == 0)
                    return 0;
            n = (size_t)snprintf(why, size, "%s = '%.200s' must be one of ", v->name, x);
            for (choice = v->choices; *choice != NULL && n < size; choice++)
                n += (size_t)snprintf(why + n, size - n, "%s%s", choice == v->choices ? "" : ", ", *choice);
            return 1;
        }
    }
    return 0;
}

/* The arrays of a getter or setter: NULL only when empty, values as long as the references. */
static int arrays_ok(HvInstance *s, const char *function, const void *vr, size_t nvr, const void *values,
                     size_t n_values, HvStatus *status)
{
    const HvApi *api = s->api;

    if (n_values != nvr) { /* FMI 3.0 only: FMI 2.0 has no nValues */
        *status = hv_refuse(s, function, "nValues = %lu, but the %lu value references are of scalars (%lu values)",
                            (unsigned long)n_values, (unsigned long)nvr, (unsigned long)nvr);
        return 0;
    }
    if (vr == NULL || values == NULL) {
        *status = hv_refuse(s, function, "%s is NULL with %s = %lu", vr == NULL ? api->vr_name : api->values_name,
                            api->nvr_name, (unsigned long)nvr);
        return 0;
    }
    return 1;
}

/* FMI 3.0's Initialization Mode: let the back end compute what the getters return. */
HvStatus hv_prepare_initial_values(HvInstance *s)
{
    if (s->api->version == 3 && s->state == HV_INITIALIZATION_MODE && hv_backend.initial_values != NULL)
        return hv_backend.initial_values(s->model);
    return HV_OK;
}

HvStatus hv_get(void *c, const char *function, int allowed, HvType type, const HvValueReference vr[], size_t nvr,
                void *values, size_t n_values)
{
    char why[400];
    size_t i, with_time = 0;
    HvStatus status;
    BEGIN(function, allowed, HV_EITHER_INTERFACE);
    if (nvr == 0 && n_values == 0)
        return HV_OK;
    if (!arrays_ok(s, function, vr, nvr, values, n_values, &status))
        return status;
    for (i = 0; i < nvr; i++) {
        if (variable_of(s, vr[i], type, why, sizeof why) == NULL)
            return hv_refuse(s, function, "%s", why);
        with_time += is_time(s, vr[i]);
    }
    status = hv_prepare_initial_values(s);
    if (status != HV_OK)
        return hv_finish(s, status);
    if (!with_time)
        return hv_finish(s, hv_backend.get(s->model, type, vr, nvr, values));
    for (i = 0; i < nvr && status == HV_OK; i++) /* FMI 3.0 with time among them: one at a time */
        if (is_time(s, vr[i]))
            ((double *)values)[i] = s->time;
        else
            status = hv_backend.get(s->model, type, vr + i, 1, (double *)values + i);
    return hv_finish(s, status);
}

HvStatus hv_set(void *c, const char *function, int allowed, HvType type, const HvValueReference vr[], size_t nvr,
                const void *values, size_t n_values)
{
    char why[600];
    size_t i;
    HvStatus status;
    BEGIN(function, allowed, HV_EITHER_INTERFACE);
    if (nvr == 0 && n_values == 0)
        return HV_OK;
    if (!arrays_ok(s, function, vr, nvr, values, n_values, &status))
        return status;
    for (i = 0; i < nvr; i++) { /* all checked before any is set: a refused call sets nothing */
        const HvVariable *v = variable_of(s, vr[i], type, why, sizeof why);
        if (v == NULL || !settable(s, vr[i], v, why, sizeof why) || value_refused(v, type, values, i, why, sizeof why))
            return hv_refuse(s, function, "%s", why);
        if (s->state == HV_CONTINUOUS_TIME_MODE && type != HV_REAL)
            return hv_refuse(s, function, "%s cannot be set in %s", v->name, hv_state_name(s, s->state));
    }
    if (type == HV_BOOLEAN) { /* any non-zero Boolean is true; pass on 0 and 1 only */
        HvBoolean normal[64];
        const HvBoolean *given = (const HvBoolean *)values;
        size_t done;
        status = HV_OK;
        for (done = 0; done < nvr && status == HV_OK; done += 64) {
            size_t n = nvr - done < 64 ? nvr - done : 64, k;
            for (k = 0; k < n; k++)
                normal[k] = given[done + k] != 0;
            status = hv_backend.set(s->model, type, vr + done, n, normal);
        }
        return hv_finish(s, status);
    }
    return hv_finish(s, hv_backend.set(s->model, type, vr, nvr, values));
}

/* ---- input and output derivatives (Co-Simulation) ------------------------------ */

/* Whether any variable of causality has derivatives (canInterpolateInputs, maxOutputDerivativeOrder > 0). */
static int declares_derivatives(HvCausality causality)
{
    size_t k;

    for (k = 0; k < hv_model_info.n_variables; k++)
        if (hv_model_info.variables[k].causality == causality && hv_model_info.variables[k].derivative_order > 0)
            return 1;
    return 0;
}

/* Why the order-th derivative of vr (a Real of causality) cannot be given or set, or 0. */
static int derivative_refused(const HvInstance *s, HvValueReference vr, HvCausality causality, HvInteger order,
                              char *why, size_t size)
{
    const HvVariable *v = variable_of(s, vr, HV_REAL, why, size);

    if (v == NULL)
        return 1;
    if (v->causality != causality) {
        snprintf(why, size, "%s is %s, not %s", v->name, causality_name(v->causality), causality_name(causality));
        return 1;
    }
    if (v->derivative_order == 0) {
        snprintf(why, size, causality == HV_INPUT ? "%s is held over a step: its derivative cannot be used"
                                                  : "%s has no time derivative the model knows", v->name);
        return 1;
    }
    if (order < 1 || order > v->derivative_order) {
        if (v->derivative_order == 1)
            snprintf(why, size, "order %d for %s: only its first derivative is %s", (int)order, v->name,
                     causality == HV_INPUT ? "used" : "known");
        else
            snprintf(why, size, "order %d for %s is not one of 1 to %d", (int)order, v->name, v->derivative_order);
        return 1;
    }
    return 0;
}

/* The arrays of a derivative call: NULL only when empty. */
static int derivative_arrays_ok(HvInstance *s, const char *function, const void *vr, size_t nvr, const void *order,
                                const void *values, HvStatus *status)
{
    const char *missing = vr == NULL ? s->api->vr_name : order == NULL ? (s->api->version == 2 ? "order" : "orders")
                          : values == NULL ? s->api->values_name : NULL;

    if (missing == NULL)
        return 1;
    *status = hv_refuse(s, function, "%s is NULL with %s = %lu", missing, s->api->nvr_name, (unsigned long)nvr);
    return 0;
}

HvStatus hv_set_input_derivatives(void *c, const char *function, int allowed, const HvValueReference vr[],
                                  size_t nvr, const HvInteger order[], const double value[])
{
    char why[400], number[40];
    size_t i;
    HvStatus status;
    BEGIN(function, allowed, HV_CS_ONLY);
    if (nvr == 0)
        return HV_OK;
    if (!declares_derivatives(HV_INPUT) || hv_backend.set_input_derivatives == NULL)
        return hv_refuse(s, function, "not provided (canInterpolateInputs is false)");
    if (!derivative_arrays_ok(s, function, vr, nvr, order, value, &status))
        return status;
    for (i = 0; i < nvr; i++) { /* all checked before any is set */
        if (derivative_refused(s, vr[i], HV_INPUT, order[i], why, sizeof why))
            return hv_refuse(s, function, "%s", why);
        if (!hv_finite_number(value[i]))
            return hv_refuse(s, function, "the derivative of %s = %s is not finite",
                             hv_model_info.variables[vr[i]].name, hv_short_real(value[i], number, sizeof number));
    }
    return hv_finish(s, hv_backend.set_input_derivatives(s->model, vr, nvr, value));
}

HvStatus hv_get_output_derivatives(void *c, const char *function, int allowed, const HvValueReference vr[],
                                   size_t nvr, const HvInteger order[], double value[], size_t n_values)
{
    char why[400];
    size_t i;
    HvStatus status;
    BEGIN(function, allowed, HV_CS_ONLY);
    if (nvr == 0 && n_values == 0)
        return HV_OK;
    if (!declares_derivatives(HV_OUTPUT) || hv_backend.get_output_derivatives == NULL)
        return hv_refuse(s, function, "not provided (maxOutputDerivativeOrder is 0)");
    if (n_values != nvr)
        return hv_refuse(s, function, "nValues = %lu, but the %lu value references are of scalars (%lu values)",
                         (unsigned long)n_values, (unsigned long)nvr, (unsigned long)nvr);
    if (!derivative_arrays_ok(s, function, vr, nvr, order, value, &status))
        return status;
    for (i = 0; i < nvr; i++)
        if (derivative_refused(s, vr[i], HV_OUTPUT, order[i], why, sizeof why))
            return hv_refuse(s, function, "%s", why);
    return hv_finish(s, hv_backend.get_output_derivatives(s->model, vr, nvr, order, value));
}

/* ---- instance names and tokens ------------------------------------------------ */


/* Whether the Unicode code point is White_Space (Unicode's PropList.txt). */
static int white_space(unsigned code)
{
    return (code >= 0x09 && code <= 0x0D) || code == 0x20 || code == 0x85 || code == 0xA0 || code == 0x1680
           || (code >= 0x2000 && code <= 0x200A) || code == 0x2028 || code == 0x2029 || code == 0x202F
           || code == 0x205F || code == 0x3000;
}

/* Whether valid UTF-8 text has no character but white space (the empty text too). */
static int blank(const char *text)
{
    const unsigned char *p = (const unsigned char *)text;

    while (*p) {
        unsigned code = *p++;
        int more = code < 0x80 ? 0 : code < 0xE0 ? 1 : code < 0xF0 ? 2 : 3;
        code &= more == 0 ? 0x7F : more == 1 ? 0x1F : more == 2 ? 0x0F : 0x07;
        while (more-- > 0)
            code = (code << 6) | (*p++ & 0x3F);
        if (!white_space(code))
            return 0;
    }
    return 1;
}

/* FMI 2.0 section 2.1.5, fmi2Instantiate: instanceName "must be non-empty (in other words, must have at least
   one character that is no white space)"; FMI 3.0 section 2.3.1: "must be a non empty string (in other words,
   must have at least one character that is not a white space)". */
int hv_instance_name_ok(const HvApi *api, const void *target, const char *function, const char *name)
{
    const char *why = name == NULL ? "instanceName is NULL"
                      : !hv_valid_utf8(name) ? "instanceName is not valid UTF-8"
                      : name[0] == '\0' ? "instanceName is empty"
                      : blank(name) ? "instanceName is blank: it needs at least one character that is not white space"
                      : NULL;

    if (why == NULL)
        return 1;
    /* a name that is not shown as given: "?" (a blank one may hold line breaks, and a message is one line) */
    hv_refuse_instantiation(api, target, function, name == NULL || !hv_valid_utf8(name) || name[0] != '\0' ? "?" : name,
                            why);
    return 0;
}

int hv_token_ok(const HvApi *api, const void *target, const char *function, const char *name, const char *token,
                const char *token_name)
{
    char why[400];

    if (token != NULL && strcmp(token, hv_model_info.guid) == 0)
        return 1;
    snprintf(why, sizeof why, "%s %.100s is not this FMU's %s", token_name,
             token == NULL ? "(NULL)" : hv_valid_utf8(token) ? token : "(invalid)", hv_model_info.guid);
    hv_refuse_instantiation(api, target, function, name, why);
    return 0;
}
