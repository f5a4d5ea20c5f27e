#include "rogue.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <bitset>
#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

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
        for (Attack a : o.attacks)
            if (is_flood(a)) floods_.push_back(a);
        if (!floods_.empty())
            flood_sock_.emplace(o.interface, o.protocol.ethertype, PacketSocket::Mode::send_only);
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
    // What the flood thread needs of the bus, published by the listening thread at each A request.
    struct BusSnapshot {
        proto::MacAddress master{};
        Stamp stamp;
        std::uint8_t module_count = 0;
        std::vector<std::uint8_t> a_request;  // the master's latest, verbatim
    };
    void publish_snapshot(std::span<const std::uint8_t> a_request);
    void flood();
    std::size_t build_garbage(std::uint64_t first, std::size_t n, const BusSnapshot& bus);
    std::size_t build_foreign(std::uint64_t first, std::size_t n, const BusSnapshot& bus, bool rebuild);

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

    // The floods: their own socket (it receives nothing), their own thread and random numbers.
    std::vector<Attack> floods_;
    std::optional<PacketSocket> flood_sock_;
    std::mutex snapshot_mutex_;
    BusSnapshot snapshot_;
    std::atomic<std::uint64_t> snapshot_version_{0};
    std::atomic<std::int64_t> flood_from_ns_{0}, flood_until_ns_{0};
    std::atomic<bool> flood_quit_{false};
    std::mt19937_64 flood_rng_{rng_()};
    // One batch of frames: garbage is written into slots, flood_foreign's kinds are templates.
    static constexpr std::size_t kSlot = proto::kEthMaxFrame + 64;
    std::vector<std::uint8_t> garbage_slots_;
    std::array<std::array<std::uint8_t, kSlot>, kForeignKinds> foreign_templates_{};
    std::array<std::size_t, kForeignKinds> foreign_length_{};
    std::vector<std::span<const std::uint8_t>> batch_;
    std::vector<std::uint8_t> batch_kind_;  // garbage: 0 group, 1 master; foreign: its ForeignKind
};

void Rogue::publish_snapshot(std::span<const std::uint8_t> a_request) {
    if (floods_.empty()) return;
    {
        std::lock_guard<std::mutex> l(snapshot_mutex_);
        snapshot_.master = *view_.master_mac();
        snapshot_.stamp = stamp();
        snapshot_.module_count = view_.module_count();
        snapshot_.a_request.assign(a_request.begin(), a_request.end());
    }
    snapshot_version_.fetch_add(1, std::memory_order_release);
}

std::size_t Rogue::build_garbage(std::uint64_t first, std::size_t n, const BusSnapshot& bus) {
    const proto::MacAddress& master = bus.master;
    for (std::size_t i = 0; i < n; ++i) {
        const bool to_group = (first + i) % 2 == 0;
        const Frame slot(garbage_slots_.data() + i * kSlot, kSlot);
        const std::size_t len =
            garbage_frame(slot, to_group ? o_.protocol.group_mac : master, flood_sock_->mac(), o_.protocol.ethertype,
                          std::uniform_int_distribution<std::size_t>(46, 200)(flood_rng_), flood_rng_);
        batch_[i] = std::span<const std::uint8_t>(slot.data(), len);
        batch_kind_[i] = to_group ? 0 : 1;
    }
    return n;
}

std::size_t Rogue::build_foreign(std::uint64_t first, std::size_t n, const BusSnapshot& bus, bool rebuild) {
    if (rebuild) {
        // Another session: what a second master's frames carry (never 0, never this run's).
        const auto other = static_cast<std::uint16_t>(bus.stamp.session + 0x5555);
        const Stamp foreign_session{bus.stamp.cycle, other != 0 ? other : std::uint16_t{1}, bus.stamp.profile};
        const Stamp next_cycle{bus.stamp.cycle + 1, bus.stamp.session, bus.stamp.profile};
        const proto::MacAddress& own = flood_sock_->mac();
        const std::uint8_t m = bus.module_count;
        auto at = [&](ForeignKind k) { return Frame(foreign_templates_[static_cast<std::size_t>(k)]); };
        auto len = [&](ForeignKind k) -> std::size_t& { return foreign_length_[static_cast<std::size_t>(k)]; };
        const proto::AuthKey none{};
        len(ForeignKind::a_request_copy) = replayed_frame(at(ForeignKind::a_request_copy), bus.a_request, nullptr);
        len(ForeignKind::b_other_session) = b_frame(at(ForeignKind::b_other_session), o_.protocol, bus.master, foreign_session, m);
        len(ForeignKind::d_other_session) = d_frame(at(ForeignKind::d_other_session), o_.protocol, bus.master,
                                                    foreign_session, 1, m, o_.torque_nm, Tagging::none, none);
        len(ForeignKind::a_request_foreign) = a_request_frame(at(ForeignKind::a_request_foreign), o_.protocol, own, next_cycle, m);
        len(ForeignKind::b_foreign) = b_frame(at(ForeignKind::b_foreign), o_.protocol, own, bus.stamp, m);
        len(ForeignKind::d_foreign) =
            d_frame(at(ForeignKind::d_foreign), o_.protocol, own, bus.stamp, 1, m, o_.torque_nm, Tagging::none, none);
    }
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const auto kind = static_cast<std::size_t>((first + i) % kForeignKinds);
        if (foreign_length_[kind] == 0) {
            ++report_[Attack::flood_foreign].skipped;
            continue;
        }
        batch_[k] = std::span<const std::uint8_t>(foreign_templates_[kind].data(), foreign_length_[kind]);
        batch_kind_[k] = static_cast<std::uint8_t>(kind);
        ++k;
    }
    return k;
}

// Each flood has its own schedule: batch j of it is due at from + j·batch/rate. The earliest
// due goes out next; a batch due while the one before was still going out is sent at once
// (counted behind); a stall longer than kMaxLag is not made up with a burst.
void Rogue::flood() {
    constexpr std::int64_t kMaxLag = 20'000'000;
    while (flood_from_ns_.load() == 0) {
        if (flood_quit_.load() || stop_.load()) return;
        rt::sleep_until_ns(rt::now_ns() + 5'000'000);
    }
    const std::int64_t from = flood_from_ns_.load(), until = flood_until_ns_.load();
    const auto batch = static_cast<std::size_t>(o_.flood_batch);
    const auto period = static_cast<std::int64_t>(1e9 * static_cast<double>(batch) / o_.flood_rate_fps);
    garbage_slots_.assign(batch * kSlot, 0);
    batch_.assign(batch, {});
    batch_kind_.assign(batch, 0);
    std::array<std::int64_t, kFloodCount> due{}, started{}, ended{};
    std::array<std::uint64_t, kFloodCount> frame_no{};
    for (std::size_t i = 0; i < floods_.size(); ++i) due[i] = from;
    std::uint64_t seen_version = 0;
    BusSnapshot bus;
    std::bitset<PacketSocket::kMaxBatch> refused;
    rt::sleep_until_ns(from);
    for (;;) {
        std::size_t f = 0;
        for (std::size_t i = 1; i < floods_.size(); ++i)
            if (due[i] < due[f]) f = i;
        if (due[f] >= until || stop_.load() || flood_quit_.load()) break;
        if (rt::now_ns() < due[f]) rt::sleep_until_ns(due[f]);
        const std::uint64_t v = snapshot_version_.load(std::memory_order_acquire);
        const bool fresh = v != seen_version;
        if (fresh) {
            std::lock_guard<std::mutex> l(snapshot_mutex_);
            bus = snapshot_;
            seen_version = v;
        }
        const Attack a = floods_[f];
        AttackCounts& c = report_[a];
        const std::size_t n = a == Attack::flood_garbage ? build_garbage(frame_no[f], batch, bus)
                                                         : build_foreign(frame_no[f], batch, bus, fresh || c.batches == 0);
        frame_no[f] += batch;
        const std::int64_t t0 = rt::now_ns();
        if (started[f] == 0) started[f] = t0;
        flood_sock_->send_batch(std::span<const std::span<const std::uint8_t>>(batch_.data(), n), refused);
        ended[f] = rt::now_ns();
        ++c.batches;
        for (std::size_t i = 0; i < n; ++i) {
            if (refused.test(i)) {
                ++c.send_errors;
                continue;
            }
            ++c.sent;
            if (a == Attack::flood_garbage)
                ++(batch_kind_[i] == 0 ? c.to_group : c.to_master);
            else {
                ++c.to_group;
                ++c.by_kind[batch_kind_[i]];
            }
        }
        due[f] += period;
        if (ended[f] > due[f]) ++c.behind_batches;
        if (due[f] < ended[f] - kMaxLag) due[f] = ended[f] - kMaxLag;
    }
    for (std::size_t i = 0; i < floods_.size(); ++i) {
        AttackCounts& c = report_[floods_[i]];
        c.flood_rate_fps = o_.flood_rate_fps;
        // To the later of the last batch's end and the next batch's due time: on schedule, the
        // flood's time is its batches' periods and the achieved rate the target.
        if (started[i] != 0) c.active_s = 1e-9 * static_cast<double>(std::max(ended[i], std::min(due[i], until)) - started[i]);
    }
}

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
            publish_snapshot(f);
            if (pending_) pending_.reset();  // the master's D of that cycle never reached us
            if (view_.session() != last_session_) {
                last_session_ = view_.session();
                ++sessions_seen_;
            }
            if (!first_cycle_ns_) {
                first_cycle_ns_ = now;
                attack_from_ns_ = now + static_cast<std::int64_t>(o_.start_after_s * 1e9);
                attack_until_ns_ = *attack_from_ns_ + static_cast<std::int64_t>(o_.duration_s * 1e9);
                flood_until_ns_.store(*attack_until_ns_);
                flood_from_ns_.store(*attack_from_ns_);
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
    // Started after apply_realtime: the flood thread has the rogue's scheduling and CPU.
    std::thread flooder;
    if (!floods_.empty()) flooder = std::thread([this] { flood(); });
    struct Join {
        std::thread& t;
        std::atomic<bool>& quit;
        ~Join() {
            quit.store(true);
            if (t.joinable()) t.join();
        }
    } join{flooder, flood_quit_};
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
    // The floods end with the window (or the stop) too; their counts are read below.
    if (attack_until_ns_ && !stop_.load()) rt::sleep_until_ns(*attack_until_ns_);
    flood_quit_.store(true);
    if (flooder.joinable()) flooder.join();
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
                {"flood_rate_fps", o_.flood_rate_fps},
                {"flood_batch", o_.flood_batch},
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
