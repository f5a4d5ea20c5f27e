#include "vdcbus/master/master_run.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>

#include "vdcbus/master/control_cycle.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::master {

Master::Master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group)
    : o_(o), bus_{transport, group} {}

Master::~Master() = default;

void Master::start_up() {
    if (!(o_.rate_hz >= 1.0 && o_.rate_hz <= proto::kMaxCycleRateHz))
        throw MasterError(2, "--rate must be in [1, 100000] Hz");
    if (!(o_.a_deadline_fraction > 0.0 && o_.a_deadline_fraction < o_.c_deadline_fraction && o_.c_deadline_fraction < 1.0))
        throw MasterError(2, "reply deadlines must satisfy 0 < --a-deadline < --c-deadline < 1 (fractions of the period)");
    std::size_t expected = o_.expected_modules;
    if (o_.robot) {
        if (expected != 0 && expected != o_.robot->modules.size())
            throw MasterError(2, "--modules " + std::to_string(expected) + " but " + o_.robot->source_file + " has " +
                                     std::to_string(o_.robot->modules.size()) + " modules");
        expected = o_.robot->modules.size();
    }
    modules_ = discover(bus_, o_, expected);
    for (auto& m : modules_) read_descriptor(bus_, o_, m);
    assemble(modules_, o_.robot);
    if (o_.verbose)
        for (const auto& m : modules_)
            std::fprintf(stderr, "vdc-master: address %u = %s (%s, serial '%s')\n", m.address, m.name.c_str(),
                         drv::to_string(m.mac).c_str(), m.serial.c_str());
    // A session id that differs from the last run's, so stale frames of that run are rejected.
    const auto session = static_cast<std::uint16_t>((static_cast<std::uint64_t>(rt::now_ns()) >> 10) % 65535 + 1);
    rt_ = make_runtime(bus_, o_, modules_, session);
    configure_all(bus_, o_, *rt_, modules_);
    ring_ = std::make_unique<rt::SpscRing<CycleRecord>>(4096);  // 4 s at 1 kHz of slack for the logger
    rt_->ring = ring_.get();
    log_ = std::make_unique<LogWriter>(*ring_, modules_.size(), o_.log_csv, o_.console_statistics);
    log_->start();
}

void Master::enable() {
    const auto bad = command_all(bus_, o_, *rt_, modules_, proto::StateCommandCode::enable, o_.management_timeout_s);
    if (!bad.empty()) {
        std::string names;
        for (const auto& b : bad) names += (names.empty() ? "" : ", ") + b;
        command_all(bus_, o_, *rt_, modules_, proto::StateCommandCode::stop, o_.management_timeout_s);
        throw MasterError(1, "ENABLE not accepted by: " + names);
    }
}

void Master::apply_realtime() {
    rt::RealtimeSettings s;
    s.lock_memory = o_.lock_memory;
    s.priority = o_.priority;
    s.cpu = o_.cpu;
    const rt::RealtimeReport r = rt::apply_realtime(s);
    // One warning per refusal; the loop runs on with what it got.
    std::size_t from = 0;
    while (from < r.warnings.size()) {
        std::size_t to = r.warnings.find('\n', from);
        if (to == std::string::npos) to = r.warnings.size();
        if (to > from)
            std::fprintf(stderr, "vdc-master: warning: %.*s (running on without it)\n", static_cast<int>(to - from),
                         r.warnings.c_str() + from);
        from = to + 1;
    }
}

CycleOutcome Master::run(std::uint64_t max_cycles) {
    MasterRuntime& m = *rt_;
    std::int64_t wake = rt::now_ns() + m.period_ns;
    CycleOutcome out;
    // Spin only in the cyclic phase: start-up and shutdown wait seconds for management replies.
    struct WaitModeScope {
        drv::Transport& t;
        ~WaitModeScope() { t.set_wait_mode(drv::WaitMode::sleep); }
    } restore{bus_.transport};
    bus_.transport.set_wait_mode(o_.wait_mode);
    for (std::uint64_t i = 0; i < max_cycles; ++i) {
        if (o_.interrupt && o_.interrupt->load(std::memory_order_relaxed) != 0) {
            out.stop = StopKind::interrupted;
            out.signal = o_.interrupt->load(std::memory_order_relaxed);
            return out;
        }
        out = run_control_cycle(m, wake);
        if (out.stop != StopKind::none) return out;
        wake += m.period_ns;
        // An overrun skips the periods already past instead of running cycles back to back.
        const std::int64_t now = rt::now_ns();
        if (wake <= now) wake += ((now - wake) / m.period_ns + 1) * m.period_ns;
    }
    return out;
}

std::string Master::describe(const CycleOutcome& o) const {
    if (o.stop == StopKind::interrupted) return "interrupted by signal " + std::to_string(o.signal);
    if (o.stop == StopKind::none || o.module < 0) return {};
    const auto& mod = modules_[static_cast<std::size_t>(o.module)];
    const std::string who = "module " + mod.name + " (address " + std::to_string(mod.address) + ")";
    if (o.stop == StopKind::fault) {
        char bits[16];
        std::snprintf(bits, sizeof bits, "0x%08x", o.fault_bits);
        return who + " reported a fault (fault bits " + bits + ": " + proto::fault_text(o.fault_bits) + ")";
    }
    return who + " lost: no " + (o.stop == StopKind::lost_a ? "A" : "C") + " reply for " + std::to_string(o.count) +
           " cycles";
}

int Master::finish(const CycleOutcome& last) {
    const bool failed = last.stop != StopKind::none;
    // Failure: STOP (zero torque, brakes); normal end: DISABLE (back to configured).
    const auto bad = command_all(bus_, o_, *rt_, modules_,
                                 failed ? proto::StateCommandCode::stop : proto::StateCommandCode::disable,
                                 o_.management_timeout_s);
    summary_.modules = modules_.size();
    summary_.rate_hz = o_.rate_hz;
    summary_.controller = to_string(o_.controller);
    summary_.profile = o_.profile == proto::Profile::compact16 ? "compact16" : "full32";
    for (const auto& m : modules_) summary_.module_names.push_back(m.name);
    if (log_) log_->finish(summary_);
    summary_.duration_s = static_cast<double>(summary_.cycles) / o_.rate_hz;
    if (failed) {
        summary_.stopped_reason = describe(last);
        if (last.module >= 0) summary_.lost_module = modules_[static_cast<std::size_t>(last.module)].name;
    }
    if (!bad.empty() && o_.verbose) {
        std::string names;
        for (const auto& b : bad) names += (names.empty() ? "" : ", ") + b;
        std::fprintf(stderr, "vdc-master: %s not acknowledged by: %s\n", failed ? "STOP" : "DISABLE", names.c_str());
    }
    if (!o_.json.empty()) {
        std::ofstream f(o_.json);
        f << summary_json(summary_);
        if (!f) std::fprintf(stderr, "vdc-master: cannot write %s\n", o_.json.c_str());
    }
    return failed ? 1 : 0;
}

int run_master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group) {
    Master master(o, transport, group);
    try {
        master.start_up();
        master.apply_realtime();  // before enable: mlockall can take a while, the modules' watchdogs cannot
        master.enable();
    } catch (const MasterError& e) {
        std::fprintf(stderr, "vdc-master: %s\n", e.what());
        return e.exit_code();
    }
    const auto cycles = static_cast<std::uint64_t>(std::llround(o.duration_s * o.rate_hz));
    const CycleOutcome last = master.run(cycles);
    const int code = master.finish(last);
    const RunSummary& s = master.summary();
    if (code != 0) std::fprintf(stderr, "vdc-master: arm stopped: %s\n", s.stopped_reason->c_str());
    std::fprintf(stderr,
                 "vdc-master: %llu cycles, missed %llu, comm p50/p99/max %.0f/%.0f/%.0f us, wake p99 %.0f us, "
                 "lost replies %llu, tracking rms %.3g rad (max %.3g)\n",
                 static_cast<unsigned long long>(s.cycles), static_cast<unsigned long long>(s.missed_deadlines), s.comm_p50,
                 s.comm_p99, s.comm_max, s.wake_p99, static_cast<unsigned long long>(s.lost_replies), s.tracking_rms,
                 s.tracking_max);
    return code;
}

}  // namespace vdc::master
