#include "stall.hpp"

#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <time.h>

#include <cerrno>

#include "vdcbus/rt/clock.hpp"

namespace vdc::hil {

StallTiming stall_process(pid_t pid, std::int64_t duration_ns) {
    StallTiming t;
    int policy = 0;
    sched_param before{};
    pthread_getschedparam(pthread_self(), &policy, &before);
    sched_param fifo{};
    fifo.sched_priority = kStallPriority;
    t.fifo = pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo) == 0;
    t.stopped_ns = rt::now_ns();
    ::kill(pid, SIGSTOP);
    rt::sleep_until_ns(t.stopped_ns + duration_ns);
    ::kill(pid, SIGCONT);
    t.continued_ns = rt::now_ns();
    pthread_setschedparam(pthread_self(), policy, &before);
    return t;
}

}  // namespace vdc::hil
