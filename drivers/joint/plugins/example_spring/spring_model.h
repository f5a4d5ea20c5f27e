/* A mass-spring-damper joint: J·q̈ = τ − k·q − c·q̇, stepped by one period per torque command
 * (semi-implicit Euler: the velocity first, then the position with the new velocity). Pure. */
#ifndef VDC_EXAMPLE_SPRING_MODEL_H
#define VDC_EXAMPLE_SPRING_MODEL_H

#include <stdint.h>

typedef struct spring_params {
    double inertia;       /* J, kg·m², > 0 */
    double stiffness;     /* k, N·m/rad, >= 0 (rest position 0) */
    double damping;       /* c, N·m·s/rad, >= 0 */
    double dt;            /* s: the time one torque command acts, > 0 */
    double q0;            /* rad: the position at power-on */
    double torque_limit;  /* N·m: a command above it trips over-current; 0: none */
    double travel;        /* rad: |q| beyond it is the position limit; 0: none */
} spring_params;

typedef struct spring_state {
    double q;         /* rad */
    double qd;        /* rad/s */
    uint64_t steps;   /* periods stepped */
} spring_state;

void spring_defaults(spring_params* p);

/* One period with `torque` applied; held = the brake holds the joint (it does not move). */
void spring_step(const spring_params* p, spring_state* s, double torque, int held);

#endif
