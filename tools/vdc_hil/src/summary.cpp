#include "summary.hpp"

#include <fstream>
#include <sstream>

namespace vdc::hil {
namespace {

std::string num(const nlohmann::json& j, int precision = 3) {
    if (j.is_null()) return "n/a";
    if (!j.is_number()) return j.dump();
    std::ostringstream s;
    s.precision(precision);
    s << j.get<double>();
    return s.str();
}

const nlohmann::json& at(const nlohmann::json& j, const char* a, const char* b = nullptr) {
    static const nlohmann::json null_value;
    if (!j.is_object() || !j.contains(a)) return null_value;
    const auto& x = j.at(a);
    if (!b) return x;
    if (!x.is_object() || !x.contains(b)) return null_value;
    return x.at(b);
}

std::string str(const nlohmann::json& j) { return j.is_string() ? j.get<std::string>() : j.dump(); }

}  // namespace

const char* const* required_summary_keys() {
    static const char* const keys[] = {"modules",
                                       "rate_hz",
                                       "duration_s",
                                       "cycles",
                                       "missed_deadlines",
                                       "comm_us",
                                       "wakeup_latency_us",
                                       "lost_replies",
                                       "tracking_rms_rad",
                                       "tracking_max_rad",
                                       "tracking_rms_first_half_rad",
                                       "tracking_rms_second_half_rad",
                                       "controller",
                                       "profile",
                                       nullptr};
    return keys;
}

nlohmann::json read_json_file(const std::string& path, std::string* error) {
    std::ifstream f(path);
    if (!f) {
        if (error) *error = path + ": not written";
        return nullptr;
    }
    try {
        return nlohmann::json::parse(f);
    } catch (const std::exception& e) {
        if (error) *error = path + ": " + e.what();
        return nullptr;
    }
}

std::string human_summary(const nlohmann::json& r) {
    std::ostringstream s;
    s << "vdc-hil: " << num(at(r, "modules")) << " modules, " << num(at(r, "rate_hz"), 6) << " Hz, "
      << num(at(r, "duration_s")) << " s, controller " << str(at(r, "controller")) << ", profile "
      << str(at(r, "profile")) << ", clock " << str(at(r, "clock")) << ", perturb "
      << num(at(r, "perturb")) << "\n";
    const auto& lost = at(r, "lost_replies");
    s << "  cycles " << num(at(r, "cycles"), 9) << ", missed deadlines " << num(at(r, "missed_deadlines"), 9)
      << ", lost replies " << (lost.is_object() ? num(at(lost, "total"), 9) : num(lost, 9)) << "\n";
    s << "  communication time us: p50 " << num(at(r, "comm_us", "p50")) << ", p99 " << num(at(r, "comm_us", "p99"))
      << ", p99.9 " << num(at(r, "comm_us", "p999")) << ", max " << num(at(r, "comm_us", "max")) << "\n";
    if (at(r, "floor").is_object())
        s << "  bus floor us:          p50 " << num(at(at(r, "floor"), "four_exchanges", "p50_us")) << ", p99 "
          << num(at(at(r, "floor"), "four_exchanges", "p99_us")) << " (the four exchanges with no work); comm p50 = "
          << num(at(r, "floor", "comm_p50_over_floor_p50")) << " x floor\n";
    s << "  wake-up latency us:    p50 " << num(at(r, "wakeup_latency_us", "p50")) << ", p99 "
      << num(at(r, "wakeup_latency_us", "p99")) << ", max " << num(at(r, "wakeup_latency_us", "max")) << "\n";
    if (at(r, "cyclictest").is_object())
        s << "  cyclictest us:         p50 " << num(at(r, "cyclictest", "p50_us")) << ", p99 "
          << num(at(r, "cyclictest", "p99_us")) << ", max " << num(at(r, "cyclictest", "max_us"))
          << "; master wake-up p99 = " << num(at(r, "cyclictest", "master_wakeup_p99_over_cyclictest_p99"))
          << " x cyclictest\n";
    s << "  tracking rad: rms " << num(at(r, "tracking_rms_rad")) << ", max " << num(at(r, "tracking_max_rad"))
      << ", rms first half " << num(at(r, "tracking_rms_first_half_rad")) << ", second half "
      << num(at(r, "tracking_rms_second_half_rad")) << "\n";
    if (!at(r, "stopped_reason").is_null()) s << "  stopped: " << str(at(r, "stopped_reason")) << "\n";
    if (!at(r, "failure").is_null()) s << "  FAILURE: " << str(at(r, "failure")) << "\n";
    const auto& mk = at(r, "fault_injection", "master_kill");
    if (mk.is_object())
        s << "  master killed at " << num(at(mk, "at_s")) << " s; arm torque zero after (s, per module): "
          << at(mk, "torque_zero_after_kill_s").dump() << "\n";
    const auto& rec = at(r, "recovery");
    if (rec.is_array())
        for (const auto& e : rec) {
            if (at(e, "kind").is_string() && at(e, "kind").get<std::string>() == "master_restart") {
                s << "  master restarted: killed at " << num(at(e, "killed_at_s")) << " s, every module enabled again "
                  << num(at(e, "time_to_running_s")) << " s later (daemons not restarted)\n";
                continue;
            }
            s << "  swap of module " << num(at(e, "module")) << " at " << num(at(e, "killed_at_s")) << " s: hold after "
              << num(at(e, "time_to_hold_s")) << " s, braked " << num(at(e, "time_to_brake_s")) << " s, replacement "
              << str(at(e, "replacement")) << " (serial " << str(at(e, "serial_after")) << "), resumed "
              << num(at(e, "time_to_resume_s")) << " s, tracking again " << num(at(e, "time_to_tracking_s"))
              << " s; rms before " << num(at(e, "tracking_rms_before_rad")) << ", after "
              << num(at(e, "tracking_rms_after_rad")) << " rad\n";
        }
    s << "  teardown: " << (at(r, "teardown", "clean").is_boolean() && at(r, "teardown", "clean").get<bool>()
                                 ? "clean"
                                 : "LEFT " + at(r, "teardown", "left").dump())
      << "\n";
    return s.str();
}

}  // namespace vdc::hil
