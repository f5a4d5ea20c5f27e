#include "vdcbus/rt/realtime.hpp"

#include "vdcbus/rt/allocation_guard.hpp"

#include <cerrno>
#include <cstring>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

namespace vdc::rt {

namespace {
void prefault_stack(std::size_t bytes) {
    // Touch the stack once so later page faults cannot happen on the RT path.
    volatile unsigned char* p = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
    for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
}
}  // namespace

RealtimeReport apply_realtime(const RealtimeSettings& s) {
    RealtimeReport r;
    if (s.lock_memory) {
        if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
            r.memory_locked = true;
        } else {
            const int err = errno;
            rlimit lim{};
            getrlimit(RLIMIT_MEMLOCK, &lim);
            r.warnings += std::string("mlockall refused (") + std::strerror(err) + "): RLIMIT_MEMLOCK is " +
                          std::to_string(lim.rlim_cur / 1024) +
                          " KiB; run as root, or raise memlock in /etc/security/limits.conf; page faults may add latency\n";
        }
    }
    if (s.prefault_stack_bytes) prefault_stack(s.prefault_stack_bytes);
    if (s.priority > 0) {
        sched_param sp{};
        sp.sched_priority = s.priority;
        const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
        if (err == 0) {
            r.fifo = true;
        } else {
            r.warnings += std::string("SCHED_FIFO priority ") + std::to_string(s.priority) + " refused (" +
                          std::strerror(err) +
                          "): needs root or CAP_SYS_NICE (setcap cap_sys_nice+ep BINARY, or rtprio in limits.conf); "
                          "running SCHED_OTHER, expect scheduling jitter\n";
        }
    }
    if (s.cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(s.cpu, &set);
        const int err = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
        if (err == 0) {
            r.pinned = true;
        } else {
            r.warnings += "CPU affinity to CPU " + std::to_string(s.cpu) + " refused (" + std::strerror(err) +
                          "): is that CPU online? (see /sys/devices/system/cpu/online)\n";
        }
    }
    return r;
}

}  // namespace vdc::rt

namespace vdc::rt {
// Programs that do not link vdc_rt_allocation_counter count nothing: this weak definition
// answers 0 and the counter's strong one replaces it in test binaries.
__attribute__((weak)) std::uint64_t thread_allocation_count() noexcept { return 0; }
}  // namespace vdc::rt
