#include "spring_model.h"

void spring_defaults(spring_params* p) {
    p->inertia = 0.01;
    p->stiffness = 0.0;
    p->damping = 0.1;
    p->dt = 0.001;
    p->q0 = 0.0;
    p->torque_limit = 0.0;
    p->travel = 0.0;
}

void spring_step(const spring_params* p, spring_state* s, double torque, int held) {
    ++s->steps;
    if (held) {
        s->qd = 0.0;
        return;
    }
    const double qdd = (torque - p->stiffness * s->q - p->damping * s->qd) / p->inertia;
    s->qd += qdd * p->dt;
    s->q += s->qd * p->dt;
}
