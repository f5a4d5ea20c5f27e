#include "vdcbus/drivers/simulated_joint.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <stdexcept>

namespace vdc::drv {
namespace {

std::int64_t monotonic_ns() noexcept {
    timespec ts{};
    ::clock_gettime(CLOCK_MONOTONIC, &ts);  // vDSO: no system call, never blocks
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The step this thread last gave up waiting for: that simulator's cycle, until one read wait
// has passed or until the thread commands a torque (which may complete the cycle, so that the
// step is due at once). Each joint maps the segment itself: the mapping's address is no name
// for the arm.
struct GaveUp {
    std::uint32_t sim = 0;
    std::uint64_t cycle = ~0ull;
    std::int64_t until_ns = 0;
};
thread_local GaveUp gave_up_here;

}  // namespace

SimulatedJoint::SimulatedJoint(const std::string& shm_name, unsigned module_index)
    : seg_(sim::SharedSegment::open(shm_name)),
      slot_(nullptr),
      index_(module_index),
      lockstep_read_wait_ns_(static_cast<std::int64_t>(0.25e9 * seg_.segment().header.period_s)) {
    const auto n = seg_.segment().header.n_modules;
    if (module_index >= n)
        throw std::runtime_error("module index " + std::to_string(module_index) + " is outside 0.." +
                                 std::to_string(n - 1) + " of simulator segment " + seg_.name());
    slot_ = &seg_.segment().slots[module_index];
    slot_->client_pid.store(static_cast<std::uint32_t>(::getpid()), std::memory_order_release);
}

SimulatedJoint::~SimulatedJoint() {
    disable();
    set_brake(true);
    slot_->client_pid.store(0, std::memory_order_release);
}

std::int64_t SimulatedJoint::heartbeat_limit_ns() const noexcept {
    const auto three_periods = static_cast<std::int64_t>(3e9 * seg_.segment().header.period_s);
    return std::max(sim::heartbeat_stale_ns, three_periods);
}

bool SimulatedJoint::simulator_running() const noexcept {
    const auto& h = seg_.segment().header;
    return h.running.load(std::memory_order_acquire) != 0 &&
           monotonic_ns() - h.heartbeat_ns.load(std::memory_order_relaxed) < heartbeat_limit_ns();
}

std::uint64_t SimulatedJoint::simulator_cycle() const noexcept {
    return seg_.segment().header.cycle.load(std::memory_order_acquire);
}

bool SimulatedJoint::read(JointReading& out) noexcept {
    if (!simulator_running()) return false;
    const auto& h = seg_.segment().header;
    // One thread serving several modules of one arm (vdc-moduled's host) gives up on a step
    // once (see gave_up_here): the next joint's read would wait for the same step, and
    // serially n reads would hold the thread for n read waits.
    const bool awaits_step = h.clock == sim::ClockMode::lockstep && last_command_tag_ != ~0ull &&
                             slot_->enabled.load(std::memory_order_relaxed) != 0 &&
                             slot_->state_cycle.load(std::memory_order_acquire) <= last_command_tag_;
    if (awaits_step && gave_up_here.sim == h.sim_pid && gave_up_here.cycle == h.cycle.load(std::memory_order_acquire) &&
        monotonic_ns() < gave_up_here.until_ns) {
        ++wait_stats_.skipped;
    } else if (awaits_step) {
        // The step usually follows within microseconds: poll for at most 50 us, then block
        // on the arm's step word (futex), never spin-yield: see sim::wait_step. `seen` is read
        // before the condition, so a step published after the check changes the word the
        // wait sleeps on. The simulator wakes the word after every step and when it stops
        // (running = 0); what it cannot announce is its own crash, seen only as a heartbeat
        // grown stale, so one sleep lasts at most until the current heartbeat would be stale
        // (then the loop re-checks; a live simulator has refreshed it by then).
        ++wait_stats_.waits;
        auto& hdr = seg_.segment().header;
        const std::int64_t start = monotonic_ns();
        const std::int64_t give_up = start + lockstep_read_wait_ns_;
        for (;;) {
            const std::uint32_t seen = hdr.step_seq.load(std::memory_order_acquire);
            if (slot_->state_cycle.load(std::memory_order_acquire) > last_command_tag_ || !simulator_running()) break;
            const std::int64_t now = monotonic_ns();
            if (now >= give_up) {
                ++wait_stats_.gave_up;
                gave_up_here = {hdr.sim_pid, hdr.cycle.load(std::memory_order_acquire), now + lockstep_read_wait_ns_};
                break;
            }
            if (now - start < 50'000) continue;
            ++wait_stats_.blocked;
            const std::int64_t stale_at = hdr.heartbeat_ns.load(std::memory_order_relaxed) + heartbeat_limit_ns();
            const std::int64_t until = std::min(give_up, std::max(stale_at, now + 1000));
            if (sim::wait_step(hdr, seen, until - now) == sim::StepWait::timed_out) ++wait_stats_.timed_out;
        }
    }
    sim::StateSample s;
    if (!sim::read_state(*slot_, s)) return false;
    out.position = s.position;
    out.velocity = s.velocity;
    out.has_velocity = true;
    out.sample = s.cycle + 1;  // cycle 0 is a valid sample; 0 stays "none yet"
    last_read_cycle_ = s.cycle;
    return true;
}

bool SimulatedJoint::command_torque(double torque) noexcept {
    if (!simulator_running() || slot_->enabled.load(std::memory_order_relaxed) == 0) return false;
    const std::int64_t now = monotonic_ns();
    std::uint64_t tag;
    if (tag_ == LockstepTag::awaited_cycle) {
        // Commands closer than a tenth of a period (a brake release's second RPDO1, microseconds
        // after the first) are one interval: the later torque answers the same step as the
        // earlier (replacing it if the arm has not stepped yet, else ignored by the arm)
        // instead of stepping the arm once more.
        const auto tenth_period = static_cast<std::int64_t>(0.1e9 * seg_.segment().header.period_s);
        const bool same_interval = last_command_tag_ != ~0ull && now - last_command_ns_ < tenth_period;
        tag = same_interval ? last_command_tag_ : simulator_cycle();
    } else {
        tag = last_read_cycle_ != ~0ull ? last_read_cycle_ : slot_->state_cycle.load(std::memory_order_acquire);
    }
    gave_up_here.cycle = ~0ull;  // this torque may complete the cycle: its step is worth a wait again
    slot_->torque.store(torque, std::memory_order_relaxed);
    slot_->last_command_ns.store(now, std::memory_order_relaxed);
    last_command_ns_ = now;
    slot_->command_count.fetch_add(1, std::memory_order_relaxed);
    slot_->command_cycle.store(tag, std::memory_order_release);  // publishes the torque
    last_command_tag_ = tag;
    sim::announce_command(seg_.segment().header);  // a lock-step arm asleep on its commands wakes
    return true;
}

bool SimulatedJoint::enable() noexcept {
    // missed_command only reports that zero was applied for a cycle: no reason to refuse power.
    if ((faults() & ~fault::missed_command) != fault::none) return false;  // incl. simulator gone
    slot_->torque.store(0.0, std::memory_order_relaxed);  // no torque left over from before
    // The drive's watchdog counts from the enable, not from a command of an earlier session.
    slot_->last_command_ns.store(monotonic_ns(), std::memory_order_relaxed);
    slot_->enabled.store(1, std::memory_order_release);
    sim::announce_command(seg_.segment().header);
    return true;
}

void SimulatedJoint::disable() noexcept {
    slot_->disabled_ns.store(monotonic_ns(), std::memory_order_relaxed);
    slot_->enabled.store(0, std::memory_order_release);
    sim::announce_command(seg_.segment().header);  // the arm stops waiting for this slot at once
}

void SimulatedJoint::set_brake(bool engaged) noexcept {
    slot_->brake.store(engaged ? 1u : 0u, std::memory_order_release);
}

FaultBits SimulatedJoint::faults() const noexcept {
    FaultBits f = slot_->faults.load(std::memory_order_acquire);
    if (!simulator_running()) f |= fault::communication;
    return f;
}

void SimulatedJoint::set_command_watchdog(std::int64_t timeout_ns) noexcept {
    slot_->watchdog_ns.store(timeout_ns > 0 ? timeout_ns : 0, std::memory_order_release);
}

void SimulatedJoint::clear_faults() noexcept {
    // The drive's watchdog is acknowledged by a disable, not by a clear while still enabled.
    const bool enabled = slot_->enabled.load(std::memory_order_acquire) != 0;
    slot_->faults.fetch_and(enabled ? fault::command_watchdog : 0u, std::memory_order_acq_rel);
}

}  // namespace vdc::drv
