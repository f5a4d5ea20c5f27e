#include "rogue.hpp"

#include <time.h>

#include <array>
#include <cstdio>
#include <memory>
#include <optional>
#include <random>

#include "bus_view.hpp"
#include "capture_file.hpp"
#include "frames.hpp"
#include "packet_socket.hpp"
#include "vdcbus/protocol/message.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"

#include <spdlog/spdlog.h>

namespace vdc::rogue {
namespace {

using json = nlohmann::ordered_json;

std::int64_t realtime_ns() {
    timespec ts{};
    ::clock_gettime(CLOCK_REALTIME, &ts);
    return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

std::string mac_text(const proto::MacAddress& m) {
    char b[18];
    std::snprintf(b, sizeof b, "%02x:%02x:%02x:%02x:%02x:%02x", m[0], m[1], m[2], m[3], m[4], m[5]);
    return b;
}

// A master → all frame of a recording: what previous_session and replay_d send.
bool is_master_frame(std::span<const std::uint8_t> f, const proto::ProtocolConfig& cfg, proto::MsgType* type) {
    const auto eth = proto::parse_eth_header(f, cfg.ethertype);
    if (!eth.ok() || eth.value.dst != cfg.group_mac) return false;
    const auto m = proto::decode_message(proto::eth_payload(f));
    if (!m.ok()) return false;
    const auto t = m.value.header.type;
    *type = t;
    return t == proto::MsgType::a_request || t == proto::MsgType::b || t == proto::MsgType::d;
}

class Rogue {
public:
    Rogue(const RogueOptions& o, const std::atomic<int>& stop)
        : o_(o), stop_(stop), sock_(o.interface, o.protocol.ethertype), view_(o.protocol),
          rng_(o.seed != 0 ? o.seed : std::random_device{}()) {
        for (const auto& [k, mac] : o.module_macs) view_.set_module_mac(static_cast<std::uint8_t>(k), mac);
        if (!o.record_file.empty()) record_ = std::make_unique<CaptureWriter>(o.record_file);
        if (!o.replay_file.empty()) {
            for (auto& f : read_capture(o.replay_file)) {
                proto::MsgType t{};
                if (is_master_frame(f, o.protocol, &t)) previous_.push_back(std::move(f));
            }
            replay_loaded_ = previous_.size();
        }
    }

    json run();

private:
    void on_frame(std::span<const std::uint8_t> f, std::int64_t arrival_ns);
    void fire_on_a_request();
    void fire_on_b();
    bool due(Attack a) const;
    void shot_done(Attack a);
    bool put(Attack a, std::size_t length, bool to_group);
    Stamp stamp() const { return {view_.cycle(), view_.session(), view_.profile()}; }
    proto::AuthKey wrong_key() { return random_key(view_.key_id(), rng_); }

    const RogueOptions& o_;
    const std::atomic<int>& stop_;
    PacketSocket sock_;
    BusView view_;
    std::mt19937_64 rng_;
    std::unique_ptr<CaptureWriter> record_;
    std::vector<std::vector<std::uint8_t>> previous_, captured_d_;
    std::size_t replay_loaded_ = 0, previous_next_ = 0, captured_next_ = 0;
    std::array<std::uint8_t, proto::kEthMaxFrame + 64> tx_{};
    AttackReport report_;
    std::array<std::int64_t, kAttackCount> next_due_ns_{};
    std::optional<std::int64_t> first_cycle_ns_, attack_from_ns_, attack_until_ns_;
    // A spoofed D waiting for the master's own D of its cycle (to tell which came first).
    struct Pending {
        Attack attack;
        std::uint32_t cycle;
        std::int64_t sent_ns;
    };
    std::optional<Pending> pending_;
    std::uint64_t frames_ = 0, a_seen_ = 0, b_seen_ = 0, d_seen_ = 0, other_seen_ = 0;
    std::uint16_t sessions_seen_ = 0, last_session_ = 0;
};

bool Rogue::due(Attack a) const {
    if (!attack_from_ns_) return false;
    const std::int64_t now = rt::now_ns();
    if (now < *attack_from_ns_ || now >= *attack_until_ns_) return false;
    for (Attack r : o_.attacks)
        if (r == a) return now >= next_due_ns_[static_cast<std::size_t>(a)];
    return false;
}

void Rogue::shot_done(Attack a) {
    const auto period = static_cast<std::int64_t>(1e9 / o_.rate_hz);
    auto& n = next_due_ns_[static_cast<std::size_t>(a)];
    n += period;
    if (n < rt::now_ns()) n = rt::now_ns() + period;  // no burst to catch up after a pause
}

bool Rogue::put(Attack a, std::size_t length, bool to_group) {
    AttackCounts& c = report_[a];
    if (length == 0) {
        ++c.skipped;
        return false;
    }
    if (!sock_.send(std::span<const std::uint8_t>(tx_.data(), length))) {
        ++c.send_errors;
        return false;
    }
    ++c.sent;
    ++(to_group ? c.to_group : c.to_master);
    return true;
}

void Rogue::fire_on_a_request() {
    const proto::MacAddress& master = *view_.master_mac();
    const proto::MacAddress& group = o_.protocol.group_mac;
    const std::uint16_t et = o_.protocol.ethertype;
    const std::uint8_t n = view_.module_count();
    if (due(Attack::garbage)) {
        for (const auto* dst : {&group, &master})
            put(Attack::garbage,
                garbage_frame(tx_, *dst, sock_.mac(), et, std::uniform_int_distribution<std::size_t>(46, 200)(rng_), rng_),
                dst == &group);
        shot_done(Attack::garbage);
    }
    if (due(Attack::bad_crc)) {
        for (const auto* dst : {&group, &master})
            put(Attack::bad_crc, bad_crc_frame(tx_, o_.protocol, *dst, sock_.mac(), stamp(), n), dst == &group);
        shot_done(Attack::bad_crc);
    }
    for (Attack a : {Attack::forge_a, Attack::forge_a_wrong_key}) {
        if (!due(a)) continue;
        const auto addr = static_cast<std::uint8_t>(o_.target_module);
        const auto& mac = view_.module_mac(addr);
        const Tagging t = a == Attack::forge_a ? Tagging::none : Tagging::wrong_key;
        put(a, mac ? a_reply_frame(tx_, o_.protocol, master, *mac, stamp(), addr, o_.position_rad, t, wrong_key()) : 0,
            false);
        shot_done(a);
    }
    if (due(Attack::replay_d)) {
        std::size_t len = 0;
        if (!captured_d_.empty()) {
            len = replayed_frame(tx_, captured_d_[captured_next_++ % captured_d_.size()], nullptr);
        }
        put(Attack::replay_d, len, true);
        shot_done(Attack::replay_d);
    }
    if (due(Attack::previous_session)) {
        std::size_t len = 0;
        proto::MsgType t{};
        if (!previous_.empty()) {
            const auto& f = previous_[previous_next_++ % previous_.size()];
            is_master_frame(f, o_.protocol, &t);
            len = replayed_frame(tx_, f, o_.replay_as_master ? &master : nullptr);
        }
        if (put(Attack::previous_session, len, true))
            ++report_[Attack::previous_session].by_type[t == proto::MsgType::a_request ? 0 : t == proto::MsgType::b ? 1 : 2];
        shot_done(Attack::previous_session);
    }
}

void Rogue::fire_on_b() {
    const proto::MacAddress& master = *view_.master_mac();
    for (Attack a : {Attack::spoof_d, Attack::spoof_d_wrong_key}) {
        if (!due(a) || pending_) continue;
        const Tagging t = a == Attack::spoof_d ? Tagging::none : Tagging::wrong_key;
        const std::int64_t now = realtime_ns();
        if (put(a, d_frame(tx_, o_.protocol, master, stamp(), 1, view_.module_count(), o_.torque_nm, t, wrong_key()),
                true))
            pending_ = Pending{a, view_.cycle(), now};
        shot_done(a);
    }
}

void Rogue::on_frame(std::span<const std::uint8_t> f, std::int64_t arrival_ns) {
    ++frames_;
    if (record_) record_->write(f, arrival_ns);
    const Observation ob = view_.observe(f);
    if (!ob.vdc) {
        ++other_seen_;
        return;
    }
    if (!ob.from_master) {
        ++other_seen_;
        return;
    }
    const std::int64_t now = rt::now_ns();
    switch (ob.type) {
        case proto::MsgType::a_request:
            ++a_seen_;
            if (pending_) pending_.reset();  // the master's D of that cycle never reached us
            if (view_.session() != last_session_) {
                last_session_ = view_.session();
                ++sessions_seen_;
            }
            if (!first_cycle_ns_) {
                first_cycle_ns_ = now;
                attack_from_ns_ = now + static_cast<std::int64_t>(o_.start_after_s * 1e9);
                attack_until_ns_ = *attack_from_ns_ + static_cast<std::int64_t>(o_.duration_s * 1e9);
                // Staggered, so the attacks of one cycle are few.
                const double step = 1e9 / o_.rate_hz / static_cast<double>(kAttackCount);
                for (std::size_t i = 0; i < kAttackCount; ++i)
                    next_due_ns_[i] = *attack_from_ns_ + static_cast<std::int64_t>(step * static_cast<double>(i));
                spdlog::info("master {} cycles (session {}, {} modules, {}): attacks from {} s on for {} s",
                             mac_text(*view_.master_mac()), view_.session(), view_.module_count(),
                             view_.tagged() ? "tagged" : "untagged", o_.start_after_s, o_.duration_s);
            }
            fire_on_a_request();
            break;
        case proto::MsgType::b:
            ++b_seen_;
            fire_on_b();
            break;
        case proto::MsgType::d:
            ++d_seen_;
            if (attack_from_ns_ && now < *attack_from_ns_ && captured_d_.size() < 10000)
                captured_d_.emplace_back(f.begin(), f.end());
            if (pending_ && pending_->cycle == ob.cycle) {
                AttackCounts& c = report_[pending_->attack];
                ++(arrival_ns > pending_->sent_ns ? c.ahead_of_master : c.behind_master);
                pending_.reset();
            }
            break;
        default: break;
    }
}

json Rogue::run() {
    rt::RealtimeSettings rs;
    rs.priority = o_.priority;
    rs.cpu = o_.cpu;
    rs.lock_memory = o_.priority > 0;
    const rt::RealtimeReport rr = rt::apply_realtime(rs);
    if (!rr.warnings.empty()) spdlog::warn("{}", rr.warnings);
    std::array<std::uint8_t, proto::kEthMaxFrame + 64> rx{};
    const std::int64_t give_up = rt::now_ns() + static_cast<std::int64_t>(o_.wait_s * 1e9);
    bool saw_master = false;
    std::string end = "attack window over";
    while (!stop_.load()) {
        const std::int64_t now = rt::now_ns();
        if (attack_until_ns_ && now >= *attack_until_ns_) break;
        if (!first_cycle_ns_ && now >= give_up) {
            end = "no master cycled within --wait";
            break;
        }
        std::int64_t arrival = 0;
        const long n = sock_.receive(rx, 100'000, &arrival);
        if (n < 0) throw SocketError("receive on " + o_.interface + " failed");
        if (n == 0) continue;
        on_frame(std::span<const std::uint8_t>(rx.data(), static_cast<std::size_t>(n)), arrival);
        saw_master = saw_master || first_cycle_ns_.has_value();
    }
    if (stop_.load()) end = "stopped by signal " + std::to_string(stop_.load());
    if (record_) record_->flush();

    json learnt = json::object();
    learnt["master_mac"] = view_.master_mac() ? json(mac_text(*view_.master_mac())) : json(nullptr);
    learnt["session"] = view_.session();
    learnt["sessions_seen"] = sessions_seen_;
    learnt["last_cycle"] = view_.cycle();
    learnt["profile"] = proto::to_string(view_.profile());
    learnt["module_count"] = view_.module_count();
    learnt["master_tagged"] = view_.tagged();
    learnt["key_id"] = view_.key_id();
    json macs = json::object();
    for (int k = 1; k <= 254; ++k)
        if (const auto& m = view_.module_mac(static_cast<std::uint8_t>(k))) macs[std::to_string(k)] = mac_text(*m);
    learnt["module_macs"] = macs;

    std::uint64_t sent = 0, errors = 0;
    for (Attack a : o_.attacks) {
        sent += report_[a].sent;
        errors += report_[a].send_errors;
    }
    std::vector<std::string> names;
    for (Attack a : o_.attacks) names.emplace_back(to_string(a));
    const double active_s =
        attack_from_ns_ ? std::max(0.0, 1e-9 * static_cast<double>(std::min(rt::now_ns(), *attack_until_ns_) -
                                                                     *attack_from_ns_))
                        : 0.0;
    return json{{"program", "vdc-rogue"},
                {"interface", o_.interface},
                {"own_mac", mac_text(sock_.mac())},
                {"exit_code", saw_master ? 0 : 1},
                {"end", end},
                {"attacks_run", names},
                {"rate_hz", o_.rate_hz},
                {"start_after_s", o_.start_after_s},
                {"duration_s", o_.duration_s},
                {"attack_active_s", active_s},
                {"torque_nm", o_.torque_nm},
                {"forged_position_rad", o_.position_rad},
                {"target_module", o_.target_module},
                {"learnt", learnt},
                {"seen", {{"frames", frames_}, {"a_request", a_seen_}, {"b", b_seen_}, {"d", d_seen_}, {"other", other_seen_}}},
                {"captured_d", captured_d_.size()},
                {"record_file", o_.record_file.empty() ? json(nullptr) : json(o_.record_file)},
                {"recorded_frames", record_ ? record_->frames() : 0},
                {"replay_file", o_.replay_file.empty() ? json(nullptr) : json(o_.replay_file)},
                {"replay_frames_loaded", replay_loaded_},
                {"replay_as_master", o_.replay_as_master},
                {"realtime", {{"fifo", rr.fifo}, {"pinned", rr.pinned}}},
                {"sent_total", sent},
                {"send_errors", errors},
                {"attacks", report_.to_json(o_.attacks)}};
}

}  // namespace

json run_rogue(const RogueOptions& o, const std::atomic<int>& stop) {
    Rogue r(o, stop);
    return r.run();
}

}  // namespace vdc::rogue
