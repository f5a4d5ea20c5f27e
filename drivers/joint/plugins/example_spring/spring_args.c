#include "spring_args.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ALLOWED_KEYS "inertia, stiffness, damping, dt, q0, torque_limit, travel"

typedef struct key_rule {
    const char* name;
    size_t offset;    /* of the double in spring_params */
    int rule;         /* see check() */
    const char* allowed;
} key_rule;

enum { POSITIVE, NON_NEGATIVE, FINITE, PERIOD };

static const key_rule kKeys[] = {
    {"inertia", offsetof(spring_params, inertia), POSITIVE, "a finite number > 0 (kg·m²)"},
    {"stiffness", offsetof(spring_params, stiffness), NON_NEGATIVE, "a finite number >= 0 (N·m/rad)"},
    {"damping", offsetof(spring_params, damping), NON_NEGATIVE, "a finite number >= 0 (N·m·s/rad)"},
    {"dt", offsetof(spring_params, dt), PERIOD, "a number in (0, 1] (s per torque command)"},
    {"q0", offsetof(spring_params, q0), FINITE, "a finite number (rad)"},
    {"torque_limit", offsetof(spring_params, torque_limit), NON_NEGATIVE, "a finite number >= 0 (N·m, 0: none)"},
    {"travel", offsetof(spring_params, travel), NON_NEGATIVE, "a finite number >= 0 (rad, 0: none)"},
};
#define N_KEYS (sizeof kKeys / sizeof kKeys[0])

static int check(int rule, double v) {
    if (!isfinite(v)) return 0;
    switch (rule) {
        case POSITIVE: return v > 0.0;
        case NON_NEGATIVE: return v >= 0.0;
        case PERIOD: return v > 0.0 && v <= 1.0;
        default: return 1;
    }
}

int spring_parse_args(const char* args, spring_params* p, char* error, size_t n) {
    spring_defaults(p);
    int seen[N_KEYS] = {0};
    const char* item = args;
    while (item != NULL && *item != '\0') {
        const char* comma = strchr(item, ',');
        const size_t len = comma != NULL ? (size_t)(comma - item) : strlen(item);
        const char* eq = memchr(item, '=', len);
        if (eq == NULL || eq == item) {
            snprintf(error, n, "'%.*s' is not key=value (keys: " ALLOWED_KEYS ")", (int)len, item);
            return -1;
        }
        const size_t key_len = (size_t)(eq - item);
        size_t k = 0;
        while (k < N_KEYS && !(strlen(kKeys[k].name) == key_len && strncmp(kKeys[k].name, item, key_len) == 0)) ++k;
        if (k == N_KEYS) {
            snprintf(error, n, "unknown key '%.*s' (allowed: " ALLOWED_KEYS ")", (int)key_len, item);
            return -1;
        }
        if (seen[k]++) {
            snprintf(error, n, "%s given twice (each key once)", kKeys[k].name);
            return -1;
        }
        /* The value, NUL-terminated, for strtod (which must consume all of it). */
        char value[64];
        const size_t value_len = len - key_len - 1;
        if (value_len == 0 || value_len >= sizeof value) {
            snprintf(error, n, "%s: '%.*s' is not a number (allowed: %s)", kKeys[k].name, (int)value_len, eq + 1,
                     kKeys[k].allowed);
            return -1;
        }
        memcpy(value, eq + 1, value_len);
        value[value_len] = '\0';
        char* end = NULL;
        const double v = strtod(value, &end);
        if (end != value + value_len) {
            snprintf(error, n, "%s: '%s' is not a number (allowed: %s)", kKeys[k].name, value, kKeys[k].allowed);
            return -1;
        }
        if (!check(kKeys[k].rule, v)) {
            snprintf(error, n, "%s: %s is out of range (allowed: %s)", kKeys[k].name, value, kKeys[k].allowed);
            return -1;
        }
        *(double*)((char*)p + kKeys[k].offset) = v;
        item = comma != NULL ? comma + 1 : NULL;
        if (item != NULL && *item == '\0') {
            snprintf(error, n, "empty item after the last ',' (keys: " ALLOWED_KEYS ")");
            return -1;
        }
    }
    return 0;
}
