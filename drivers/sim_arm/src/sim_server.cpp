#include "vdcbus/drivers/sim_server.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vdcbus/drivers/joint_hardware.hpp"

namespace vdc::drv {
namespace {

std::int64_t now_ns() noexcept {
    timespec ts{};
    ::clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t t) noexcept {
    timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
    while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
    }
}

}  // namespace

SimServer::SimServer(SimArm& arm, sim::SharedSegment& segment, const RobotDescription& truth,
                     const SimServerOptions& options)
    : arm_(arm), seg_(segment.segment()), opt_(options), n_(arm.joints()) {
    if (static_cast<int>(seg_.header.n_modules) != n_ || static_cast<int>(truth.modules.size()) != n_)
        throw std::invalid_argument("simulator: arm, robot and shared segment disagree on the module count");
    if (!(options.command_timeout_s > 0.0)) throw std::invalid_argument("--command-timeout must be > 0");
    for (const auto& m : truth.modules) torque_limit_.push_back(m.limits.torque);
    tau_.assign(static_cast<std::size_t>(n_), 0.0);
    sensors_ = PlantSensors(arm.plant(), n_, options.period_s);
    pre_q_.assign(static_cast<std::size_t>(n_), 0.0);
    pre_qd_.assign(static_cast<std::size_t>(n_), 0.0);
    mean_tau_.assign(static_cast<std::size_t>(n_), 0.0);
    was_enabled_.assign(static_cast<std::size_t>(n_), 0);
    tripped_.assign(static_cast<std::size_t>(n_), 0);
    sum_.missed_commands.assign(static_cast<std::size_t>(n_), 0);
    sum_.saturated.assign(static_cast<std::size_t>(n_), 0);
    sum_.commands.assign(static_cast<std::size_t>(n_), 0);
    sum_.torque_off.assign(static_cast<std::size_t>(n_), {});
    if (options.truth && n_ > TruthRow::kMaxJoints)
        throw std::invalid_argument("simulator: the truth log takes at most " + std::to_string(TruthRow::kMaxJoints) +
                                    " joints");
    if (options.record && !options.truth) {
        const double expect = options.duration_s > 0.0 ? options.duration_s : 60.0;
        rows_.reserve(static_cast<std::size_t>(expect / options.period_s + 2) * static_cast<std::size_t>(1 + 3 * n_));
    }
}

double SimServer::reported_position(int k) const noexcept {
    return sensors_.active() ? sensors_.position(k) : arm_.sensor_position(k);
}

double SimServer::reported_velocity(int k) const noexcept {
    return sensors_.active() ? sensors_.velocity(k) : arm_.sensor_velocity(k);
}

void SimServer::publish(std::uint64_t cycle, const double* applied) noexcept {
    if (sensors_.active()) {
        for (int k = 0; k < n_; ++k) {
            if (sensors_started_)
                sensors_.sample(k, arm_.sensor_position(k), arm_.sensor_velocity(k), applied[k]);
            else
                sensors_.start(k, arm_.sensor_position(k), arm_.sensor_velocity(k), applied[k]);
            sim::write_state(seg_.slots[k], {cycle, sensors_.position(k), sensors_.velocity(k), sensors_.torque(k)});
        }
        sensors_started_ = true;
    } else {
        for (int k = 0; k < n_; ++k)
            sim::write_state(seg_.slots[k], {cycle, arm_.sensor_position(k), arm_.sensor_velocity(k), applied[k]});
    }
    seg_.header.sim_time.store(static_cast<double>(cycle) * opt_.period_s, std::memory_order_relaxed);
    seg_.header.cycle.store(cycle, std::memory_order_release);
    // Lock-step clients block on the arm's step word until the step their torque completes:
    // one FUTEX_WAKE for all of them, none when nobody waits (a system call per slot used to
    // cost ~1 us each, every step).
    if (sim::announce_step(seg_.header)) ++sum_.step_wakes;
    if (allocs_) allocs_->check(cycle);  // the end of every cycle of run()
}

// An enabled → disabled transition: from now on the arm applies zero for module k.
void SimServer::observe_enable(int k, std::int64_t t) noexcept {
    auto& slot = seg_.slots[k];
    const std::uint32_t en = slot.enabled.load(std::memory_order_acquire);
    auto& was = was_enabled_[static_cast<std::size_t>(k)];
    if (was && !en) {
        auto& st = sum_.torque_off[static_cast<std::size_t>(k)];
        ++st.events;
        const std::int64_t off = slot.disabled_ns.load(std::memory_order_relaxed);
        const std::int64_t last = slot.last_command_ns.load(std::memory_order_relaxed);
        if (off > 0) st.max_disable_to_zero_s = std::max(st.max_disable_to_zero_s, 1e-9 * static_cast<double>(t - off));
        if (last > 0)
            st.max_last_command_to_zero_s = std::max(st.max_last_command_to_zero_s, 1e-9 * static_cast<double>(t - last));
        // Show the zero at once (the query reads applied_torque), not only after the next step.
        // Same cycle: no step, so nobody's wait condition changes and nobody is woken.
        sim::write_state(slot, {cycle_, reported_position(k), reported_velocity(k), 0.0});
    }
    if (!en) tripped_[static_cast<std::size_t>(k)] = 0;  // a disable acknowledges the drive's watchdog
    was = en;
}

std::int64_t SimServer::watchdog_expiry(int k) const noexcept {
    const auto& slot = seg_.slots[k];
    const auto ku = static_cast<std::size_t>(k);
    const std::int64_t w = slot.watchdog_ns.load(std::memory_order_acquire);
    if (w <= 0 || !was_enabled_[ku] || tripped_[ku]) return INT64_MAX;
    return slot.last_command_ns.load(std::memory_order_acquire) + w;
}

bool SimServer::check_watchdog(int k, std::int64_t t) noexcept {
    const auto ku = static_cast<std::size_t>(k);
    if (tripped_[ku]) return true;
    if (t <= watchdog_expiry(k)) return false;
    auto& slot = seg_.slots[k];
    tripped_[ku] = 1;
    slot.watchdog_trips.fetch_add(1, std::memory_order_relaxed);
    slot.faults.fetch_or(fault::command_watchdog, std::memory_order_acq_rel);
    auto& st = sum_.torque_off[ku];
    ++st.watchdog_trips;
    const std::int64_t last = slot.last_command_ns.load(std::memory_order_relaxed);
    st.max_last_command_to_trip_s = std::max(st.max_last_command_to_trip_s, 1e-9 * static_cast<double>(t - last));
    sim::write_state(slot, {cycle_, reported_position(k), reported_velocity(k), 0.0});  // the zero shows at once
    return true;
}

double SimServer::decide_torque(int k, bool command_present) noexcept {
    auto& slot = seg_.slots[k];
    const auto ku = static_cast<std::size_t>(k);
    const bool enabled = slot.enabled.load(std::memory_order_acquire) != 0;
    // A tripped watchdog holds the joint on its brake whatever the client last asked.
    const bool braked = tripped_[ku] || slot.brake.load(std::memory_order_acquire) != 0;
    arm_.set_brake(k, braked);
    sum_.commands[ku] = slot.command_count.load(std::memory_order_relaxed);
    if (!enabled || tripped_[ku]) {
        arm_.cut_drive(k);  // a drive switched off delivers nothing at once (no current-loop lag)
        if (tripped_[ku]) slot.faults.fetch_or(fault::command_watchdog, std::memory_order_acq_rel);  // latched
        return 0.0;
    }
    if (!command_present) {
        ++sum_.missed_commands[ku];
        slot.missed_commands.fetch_add(1, std::memory_order_relaxed);
        slot.faults.fetch_or(fault::missed_command, std::memory_order_acq_rel);
        return 0.0;
    }
    if (braked) return 0.0;
    double tau = slot.torque.load(std::memory_order_relaxed);
    if (!std::isfinite(tau)) tau = 0.0;
    const double lim = torque_limit_[ku];
    if (lim > 0.0 && std::abs(tau) > lim) {
        tau = std::copysign(lim, tau);
        ++sum_.saturated[ku];
        slot.saturated.fetch_add(1, std::memory_order_relaxed);
    }
    return tau;
}

void SimServer::record_row(double t, const double* q, const double* qd, const double* tau) {
    if (opt_.truth) {
        TruthRow r;
        r.width = static_cast<std::uint32_t>(1 + 3 * n_);
        r.v[0] = t;
        for (int k = 0; k < n_; ++k) {
            r.v[1 + k] = q[k];
            r.v[1 + n_ + k] = qd[k];
            r.v[1 + 2 * n_ + k] = tau[k];
        }
        if (!opt_.truth->push(r)) ++sum_.truth_rows_dropped;
        return;
    }
    if (!opt_.record) return;
    rows_.push_back(t);
    for (int k = 0; k < n_; ++k) rows_.push_back(q[k]);
    for (int k = 0; k < n_; ++k) rows_.push_back(qd[k]);
    for (int k = 0; k < n_; ++k) rows_.push_back(tau[k]);
}

void SimServer::step_and_record() {
    // The row holds the state at the period's start (the link's true q, q̇) and the torque that
    // acted over it; with drive effects that is known only after the step.
    const double t = arm_.time();
    for (int k = 0; k < n_; ++k) {
        pre_q_[static_cast<std::size_t>(k)] = arm_.position(k);
        pre_qd_[static_cast<std::size_t>(k)] = arm_.velocity(k);
    }
    if (!arm_.drive_effects()) {
        record_row(t, pre_q_.data(), pre_qd_.data(), tau_.data());
        arm_.step_period(tau_.data());
        return;
    }
    arm_.step_period(tau_.data());
    for (int k = 0; k < n_; ++k) mean_tau_[static_cast<std::size_t>(k)] = arm_.mean_applied_torque(k);
    record_row(t, pre_q_.data(), pre_qd_.data(), mean_tau_.data());
}

bool SimServer::duration_reached(std::uint64_t cycle) const noexcept {
    // Half a period of slack: cycle·T is a product of doubles.
    return opt_.duration_s > 0.0 && static_cast<double>(cycle) * opt_.period_s >= opt_.duration_s - 0.5 * opt_.period_s;
}

void SimServer::run_lockstep(const std::atomic<bool>& stop) {
    const auto timeout_ns = static_cast<std::int64_t>(opt_.command_timeout_s * 1e9);
    while (!stop.load(std::memory_order_relaxed) && !duration_reached(cycle_)) {
        // Wait for every enabled module's torque for cycle_; bounded by the timeout.
        // Wait for every enabled module's torque for cycle_; bounded by the timeout. Spin
        // briefly (a daemon in a tight loop answers within microseconds), then sleep on the
        // segment's command word, which every client's command, enable and disable wakes: no
        // polling, so the daemons get the CPU (where reading the clock is a system call, in
        // User-Mode Linux, a 20 us poll loop took a third of it).
        auto& hdr = seg_.header;
        const std::int64_t wait_start = now_ns();
        std::int64_t deadline = wait_start + timeout_ns;
        bool stopped = false;
        for (;;) {
            const std::uint32_t seen = hdr.command_seq.load(std::memory_order_acquire);
            const std::int64_t t = now_ns();
            hdr.heartbeat_ns.store(t, std::memory_order_relaxed);
            bool any = false, ready = true;
            std::int64_t watchdog_at = INT64_MAX;  // the first watchdog of a module still awaited
            for (int k = 0; k < n_; ++k) {
                observe_enable(k, t);
                if (!was_enabled_[static_cast<std::size_t>(k)] || check_watchdog(k, t)) continue;
                any = true;
                if (seg_.slots[k].command_cycle.load(std::memory_order_acquire) != cycle_) {
                    ready = false;
                    const std::int64_t expiry = watchdog_expiry(k);
                    if (expiry != INT64_MAX) watchdog_at = std::min(watchdog_at, expiry + 1);
                }
            }
            if (any && ready) break;
            if (stop.load(std::memory_order_relaxed)) {
                stopped = true;
                break;
            }
            if (!any) deadline = t + timeout_ns;  // nobody drives the arm: it waits, time stands still
            else if (t >= deadline) break;
            if (any && t - wait_start < 50'000) continue;
            const std::int64_t wake = std::min(deadline, watchdog_at);
            sim::wait_command(hdr, seen, std::max<std::int64_t>(1000, std::min(wake - t, sim::command_wait_slice_ns)));
        }
        if (stopped) break;
        const std::int64_t decided = now_ns();
        for (int k = 0; k < n_; ++k) {
            const bool present = seg_.slots[k].command_cycle.load(std::memory_order_acquire) == cycle_;
            if (!present && was_enabled_[static_cast<std::size_t>(k)]) check_watchdog(k, decided);
            tau_[static_cast<std::size_t>(k)] = decide_torque(k, present);
        }
        step_and_record();
        ++cycle_;
        publish(cycle_, applied());
    }
}

void SimServer::run_realtime(const std::atomic<bool>& stop) {
    const auto period_ns = static_cast<std::int64_t>(std::llround(opt_.period_s * 1e9));
    const auto timeout_ns = static_cast<std::int64_t>(opt_.command_timeout_s * 1e9);
    std::int64_t tick = now_ns();
    while (!stop.load(std::memory_order_relaxed) && !duration_reached(cycle_)) {
        const std::int64_t t = now_ns();
        seg_.header.heartbeat_ns.store(t, std::memory_order_relaxed);
        for (int k = 0; k < n_; ++k) {
            observe_enable(k, t);
            // With the drive's watchdog armed the last torque holds until it trips; without,
            // a command older than --command-timeout counts as missing (zero for the tick).
            const std::int64_t last = seg_.slots[k].last_command_ns.load(std::memory_order_acquire);
            const bool armed = seg_.slots[k].watchdog_ns.load(std::memory_order_acquire) > 0;
            const bool fresh = armed ? !(was_enabled_[static_cast<std::size_t>(k)] && check_watchdog(k, t))
                                     : last > 0 && t - last <= timeout_ns;
            tau_[static_cast<std::size_t>(k)] = decide_torque(k, fresh);
        }
        step_and_record();
        tick += period_ns;
        if (now_ns() > tick) {
            ++sum_.overruns;
            if (now_ns() > tick + 10 * period_ns) tick = now_ns();  // far behind: resynchronise
        }
        sleep_until_ns(tick);
        ++cycle_;
        publish(cycle_, applied());
    }
}

SimRunSummary SimServer::run(const std::atomic<bool>& stop) {
    const std::int64_t start = now_ns();
    allocs_.emplace(start);
    cycle_ = seg_.header.cycle.load(std::memory_order_acquire);
    std::fill(tau_.begin(), tau_.end(), 0.0);
    publish(cycle_, applied());
    seg_.header.heartbeat_ns.store(now_ns(), std::memory_order_relaxed);
    seg_.header.running.store(1, std::memory_order_release);
    if (opt_.clock == sim::ClockMode::lockstep)
        run_lockstep(stop);
    else
        run_realtime(stop);
    seg_.header.running.store(0, std::memory_order_release);
    if (sim::announce_step(seg_.header)) ++sum_.step_wakes;  // blocked clients see running = 0 now
    allocs_->check(cycle_);
    sum_.rt_allocations = allocs_->allocations();
    sum_.rt_first_allocation_cycle = allocs_->seen() ? allocs_->first_pass() : 0;
    sum_.rt_first_allocation_after_ns = allocs_->seen() ? allocs_->first_after_ns() : -1;
    allocs_.reset();
    sum_.cycles = cycle_;
    sum_.sim_time_s = static_cast<double>(cycle_) * opt_.period_s;
    sum_.wall_time_s = 1e-9 * static_cast<double>(now_ns() - start);
    sum_.final_q.clear();
    for (int k = 0; k < n_; ++k) sum_.final_q.push_back(arm_.position(k));
    return sum_;
}

}  // namespace vdc::drv
