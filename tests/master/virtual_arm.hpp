// The master's test arm: one MasterNode and N real ModuleNodes (vdc-moduled's core) joined by
// a virtual bus in virtual time, over a rigid-body plant (KDL forward dynamics of the same
// descriptors plus the drive terms) that integrates one period each time the master starts a
// cycle. No threads, no clock, no sockets: the same inputs give the same bytes.
//
// Each hop takes `latency_ns`; a module's replies can be dropped, delayed, duplicated or sent
// from another MAC (ModuleFaults), and any frame can be injected.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <kdl/chaindynparam.hpp>

#include "fake_joint.hpp"
#include "vdcbus/master/baseline_laws.hpp"
#include "vdcbus/master/master_node.hpp"
#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/protocol/message.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/allocation_guard.hpp"

namespace vdc::test {

class Plant {
public:
    Plant(const RobotDescription& r)
        : desc_(r.modules), chain_(master::kdl_chain_of(r.modules, r.base_mount)),
          dyn_(chain_, KDL::Vector(r.gravity.x(), r.gravity.y(), r.gravity.z())), n_(r.modules.size()),
          q(n_, 0.0), qd(n_, 0.0), tau(n_, 0.0) {}

    // Semi-implicit Euler over dt with the torques last commanded. A braked joint stands still
    // (its acceleration is 0; the others move with it locked).
    void step(double dt) {
        const unsigned n = static_cast<unsigned>(n_);
        KDL::JntArray jq(n), jqd(n), c(n), g(n);
        KDL::JntSpaceInertiaMatrix M(n);
        for (unsigned i = 0; i < n; ++i) {
            jq(i) = q[i];
            jqd(i) = qd[i];
        }
        dyn_.JntToMass(jq, M);
        dyn_.JntToCoriolis(jq, jqd, c);
        dyn_.JntToGravity(jq, g);
        Eigen::MatrixXd A = M.data;
        Eigen::VectorXd rhs(n);
        for (unsigned i = 0; i < n; ++i) {
            const Drive& d = desc_[i].drive;
            A(i, i) += d.rotor_inertia;
            const double sgn = (qd[i] > 0) - (qd[i] < 0);
            rhs(i) = tau[i] - c(i) - g(i) - d.coulomb * sgn - d.viscous * qd[i] - d.offset;
        }
        std::vector<unsigned> free;
        for (unsigned i = 0; i < n; ++i)
            if (!braked[i]) free.push_back(i);
        Eigen::MatrixXd Af(free.size(), free.size());
        Eigen::VectorXd rf(free.size());
        for (std::size_t a = 0; a < free.size(); ++a) {
            rf(static_cast<Eigen::Index>(a)) = rhs(free[a]);
            for (std::size_t b = 0; b < free.size(); ++b)
                Af(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = A(free[a], free[b]);
        }
        const Eigen::VectorXd qdd = Af.ldlt().solve(rf);
        for (unsigned i = 0; i < n; ++i)
            if (braked[i]) qd[i] = 0.0;
        for (std::size_t a = 0; a < free.size(); ++a) qd[free[a]] += qdd(static_cast<Eigen::Index>(a)) * dt;
        for (unsigned i = 0; i < n; ++i) q[i] += qd[i] * dt;
        ++steps;
    }
    // What holds the arm still at q: gravity plus each drive's constant offset.
    std::vector<double> holding_torque(const std::vector<double>& at) {
        const unsigned n = static_cast<unsigned>(n_);
        KDL::JntArray jq(n), g(n);
        for (unsigned i = 0; i < n; ++i) jq(i) = at[i];
        dyn_.JntToGravity(jq, g);
        std::vector<double> out(n_);
        for (unsigned i = 0; i < n; ++i) out[i] = g(i) + desc_[i].drive.offset;
        return out;
    }

private:
    std::vector<ModuleDescriptor> desc_;
    KDL::Chain chain_;
    KDL::ChainDynParam dyn_;
    std::size_t n_;

public:
    std::vector<double> q, qd, tau;
    std::vector<bool> braked = std::vector<bool>(n_, false);
    std::uint64_t steps = 0;
};

// What a module's replies suffer on the way to the master.
struct ModuleFaults {
    bool silent = false;           // it answers nothing (its replies are lost)
    bool unplugged = false;        // nothing reaches it and nothing comes from it (cable out)
    std::int64_t extra_delay_ns = 0;
    bool duplicate = false;        // every reply arrives twice
    bool wrong_source = false;     // its replies come from another MAC (a masquerading node)
    bool stuck = false;            // its joint is blocked (a collision): it does not move, whatever the torque
};

inline drv::MacAddress module_mac(std::size_t k) { return {0x02, 0x00, 0x00, 0x00, 0x01, static_cast<std::uint8_t>(k + 1)}; }
inline constexpr drv::MacAddress kMasterMac{0x02, 0x00, 0x00, 0x00, 0x00, 0xfe};

class VirtualArm {
public:
    // `robot`: the modules that exist on the bus (their descriptors are what they report).
    // With a bus key in `o`, the modules get it too unless `modules_have_key` is false.
    VirtualArm(const RobotDescription& robot, const master::MasterOptions& o,
               moduled::ControllerMode mode = moduled::ControllerMode::vdc, bool modules_have_key = true)
        : plant(robot), robot_(robot), options_(o), modules_have_key_(modules_have_key),
          group_{proto::ProtocolConfig{}.group_mac, 0} {
        const std::size_t n = robot.modules.size();
        faults.resize(n);
        identities_.reserve(n);  // the nodes keep views of their identity
        for (std::size_t k = 0; k < n; ++k) {
            texts_.push_back(std::make_unique<std::string>(moduled::descriptor_text(robot.modules[k])));
            moduled::NodeIdentity id;
            id.name = proto::fixed_text<32>(robot.modules[k].name.c_str());
            id.serial = proto::fixed_text<16>(("SN" + std::to_string(k + 1)).c_str());
            id.descriptor_text = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(texts_[k]->data()),
                                                               texts_[k]->size());
            id.descriptor_hash = moduled::descriptor_hash(*texts_[k]);
            identities_.push_back(id);
            joints.push_back(std::make_unique<FakeJoint>());
            moduled::NodeOptions no;
            no.controller = mode;
            if (o.auth && modules_have_key) give_key(no, k);
            modules.push_back(std::make_unique<moduled::ModuleNode>(robot.modules[k], robot.control, identities_.back(), no,
                                                                    *joints[k]));
        }
        node = std::make_unique<master::MasterNode>(o, group_, 1500);
        dt_ = 1.0 / o.rate_hz;
    }

    // Start-up to running (or failure): returns the phase reached.
    master::MasterPhase start_up() {
        deliver_from_master(node->start(now));
        run_until([&] { return node->phase() == master::MasterPhase::ready || finished(); }, 30'000'000'000);
        if (node->phase() != master::MasterPhase::ready) return node->phase();
        deliver_from_master(node->enable(now));
        run_until([&] { return node->phase() != master::MasterPhase::enabling; }, 1'000'000'000);
        return node->phase();
    }
    bool finished() const {
        return node->phase() == master::MasterPhase::done || node->phase() == master::MasterPhase::failed;
    }
    // Runs until `stop()` or `limit_ns` of virtual time passed. Returns stop()'s last value.
    bool run_until(const std::function<bool()>& stop, std::int64_t limit_ns) {
        const std::int64_t end = now + limit_ns;
        while (!stop()) {
            std::int64_t t = node->next_deadline_ns();
            for (auto& m : modules) t = std::min(t, m->next_deadline_ns());
            if (!queue_.empty()) t = std::min(t, queue_.begin()->first.first);
            if (t > end) {
                now = end;
                return stop();
            }
            now = std::max(now, t);
            step();
        }
        return true;
    }
    // Runs `cycles` more control cycles (or until the run ends).
    bool run_cycles(std::uint64_t cycles) {
        const std::uint64_t target = node->runtime().cycles_run + cycles;
        return run_until([&] { return finished() || node->runtime().cycles_run >= target; },
                         static_cast<std::int64_t>((static_cast<double>(cycles) + 10) * dt_ * 1e9 * 4));
    }
    // The master process dies and a new one is started on the same interface (same MAC): the
    // new node exists but has not started; start_up() runs it.
    void restart_master(const master::MasterOptions& o) {
        node = std::make_unique<master::MasterNode>(o, group_, 1500);
        started_cycles_ = 0;
    }
    // Module k is swapped for a spare (a new node on the same joint and MAC, booting): with
    // `descriptor` and `serial`. The old node is gone without a word, like a pulled module.
    void replace_module(std::size_t k, const ModuleDescriptor& descriptor, const std::string& serial,
                        moduled::ControllerMode mode = moduled::ControllerMode::vdc) {
        texts_.push_back(std::make_unique<std::string>(moduled::descriptor_text(descriptor)));
        moduled::NodeIdentity id;
        id.name = proto::fixed_text<32>(descriptor.name.c_str());
        id.serial = proto::fixed_text<16>(serial.c_str());
        id.descriptor_text = std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(texts_.back()->data()),
                                                           texts_.back()->size());
        id.descriptor_hash = moduled::descriptor_hash(*texts_.back());
        spare_identities_.push_back(std::make_unique<moduled::NodeIdentity>(id));
        moduled::NodeOptions no;
        no.controller = mode;
        if (options_.auth && modules_have_key_) give_key(no, k);
        *joints[k] = FakeJoint{};
        modules[k] = std::make_unique<moduled::ModuleNode>(descriptor, robot_.control, *spare_identities_.back(), no,
                                                           *joints[k]);
        plant.braked[k] = joints[k]->brake;
    }
    // The operator's resume (vdc-master: SIGUSR1): returns how many frames the master sent.
    std::size_t request_resume() {
        const master::NodeStep s = call_master([&] { return node->request_resume(now); });
        deliver_from_master(s);
        return s.send.size();
    }
    // Put a message on the bus as if `source` had sent it to the master at now + latency.
    void inject_to_master(std::span<const std::uint8_t> bytes, const drv::MacAddress& source, std::int64_t delay_ns = 0) {
        push(now + latency_ns + delay_ns, {-1, std::vector<std::uint8_t>(bytes.begin(), bytes.end()), {source, 0}, true});
    }

    Plant plant;
    // Each module's joint: it reads the plant and drives it (sync_joint), through the interface.
    std::vector<std::unique_ptr<FakeJoint>> joints;
    std::vector<std::unique_ptr<moduled::ModuleNode>> modules;
    std::vector<ModuleFaults> faults;
    std::unique_ptr<master::MasterNode> node;
    std::int64_t now = 1'000'000'000;
    std::int64_t latency_ns = 20'000;
    // Called with each frame the master sends (before it is delivered) and with each cycle's
    // start; tests record what crossed the wire.
    std::function<void(const master::TxFrame&)> on_master_frame;
    // Changes each frame module k sends before it is delivered (a broken or foreign module);
    // clearing it drops the frame.
    std::function<void(std::size_t, std::vector<std::uint8_t>&)> rewrite_module_frame;
    // Called with each frame module k sends to the master (before it is delivered).
    std::function<void(std::size_t, const std::vector<std::uint8_t>&)> on_module_frame;
    // With a key: the memo the modules share for group frames' tags (proto::TagMemo).
    proto::TagMemo group_tags;
    // Allocations made inside MasterNode calls once it is running.
    std::uint64_t running_allocations = 0;
    std::uint64_t running_calls = 0;
    // With count_every_call: allocations made inside every MasterNode call (held, resuming,
    // stopping too), as vdc-master counts its real-time thread from the enable on.
    bool count_every_call = false;
    std::uint64_t every_call_allocations = 0;

private:
    struct Delivery {
        int to;  // -1: the master; k: module k
        std::vector<std::uint8_t> bytes;
        drv::Address source;
        bool unicast;
    };

    void push(std::int64_t at, Delivery d) { queue_.emplace(std::make_pair(at, seq_++), std::move(d)); }

    void deliver_from_master(const master::NodeStep& s) {
        for (const auto& f : s.send) {
            if (on_master_frame) on_master_frame(f);
            const auto v = proto::decode_message(f.message());
            // The plant moves one period between two A requests (lock step with the master).
            if (v.ok() && v.value.header.type == proto::MsgType::a_request && started_cycles_++ > 0) plant.step(dt_);
            const std::vector<std::uint8_t> bytes(f.bytes.begin(), f.bytes.begin() + static_cast<std::ptrdiff_t>(f.length));
            for (std::size_t k = 0; k < modules.size(); ++k) {
                if (faults[k].unplugged) continue;
                const bool unicast = f.to.mac == module_mac(k);
                if (unicast || f.to.mac == group_.mac) push(now + latency_ns, {static_cast<int>(k), bytes, {kMasterMac, 0}, unicast});
            }
        }
    }

    void deliver_from_module(std::size_t k, std::span<const moduled::ReplyFrame> out, std::size_t n) {
        const ModuleFaults& f = faults[k];
        if (f.silent || f.unplugged) return;
        for (std::size_t i = 0; i < n; ++i) {
            std::vector<std::uint8_t> bytes(out[i].bytes.begin(),
                                            out[i].bytes.begin() + static_cast<std::ptrdiff_t>(out[i].length));
            if (rewrite_module_frame) rewrite_module_frame(k, bytes);
            if (bytes.empty()) continue;  // the rewrite dropped it
            const drv::MacAddress src = f.wrong_source ? drv::MacAddress{0x02, 0, 0, 0, 0x0e, 0x0e} : module_mac(k);
            if (on_module_frame) on_module_frame(k, bytes);
            push(now + latency_ns + f.extra_delay_ns, {-1, bytes, {src, 0}, true});
            if (f.duplicate) push(now + latency_ns + f.extra_delay_ns + 1'000, {-1, bytes, {src, 0}, true});
        }
    }

    master::NodeStep call_master(const std::function<master::NodeStep()>& call) {
        if (count_every_call) {
            rt::AllocationGuard guard;
            const master::NodeStep s = call();
            every_call_allocations += guard.allocations();
            return s;
        }
        if (node->phase() != master::MasterPhase::running) return call();
        rt::AllocationGuard guard;
        const master::NodeStep s = call();
        running_allocations += guard.allocations();
        ++running_calls;
        return s;
    }

    // The joint reads the plant's state; the torque it applies (enabled, brake released)
    // drives the plant until it changes.
    template <class F>
    void sync_joint(std::size_t k, F&& call) {
        FakeJoint& j = *joints[k];
        j.reading = {plant.q[k], plant.qd[k], true, plant.steps};
        call();
        plant.tau[k] = j.enabled && !j.brake ? j.torque : 0.0;
        plant.braked[k] = j.brake || faults[k].stuck;
    }

    // Everything due at `now`: queued frames first (in send order), then the deadlines.
    void step() {
        while (!queue_.empty() && queue_.begin()->first.first <= now) {
            auto it = queue_.begin();
            Delivery d = std::move(it->second);
            queue_.erase(it);
            if (d.to < 0) {
                if (finished()) continue;
                deliver_from_master(call_master([&] { return node->handle(d.bytes, d.source, now); }));
            } else {
                const auto k = static_cast<std::size_t>(d.to);
                sync_joint(k, [&] {
                    // The module's edge knows its master's MAC from the CONFIGURE it accepted.
                    const bool from_master = d.source.mac == kMasterMac && modules[k]->session() != 0;
                    const auto r = modules[k]->handle(d.bytes, now, d.unicast, replies_, from_master,
                                                      drv::station_bytes(d.source).span());
                    deliver_from_module(k, replies_, r.replies);
                    const std::size_t t = modules[k]->tick(now, replies_);
                    deliver_from_module(k, replies_, t);
                });
            }
        }
        for (std::size_t k = 0; k < modules.size(); ++k)
            if (modules[k]->next_deadline_ns() <= now)
                sync_joint(k, [&] { deliver_from_module(k, replies_, modules[k]->tick(now, replies_)); });
        if (!finished() && node->next_deadline_ns() <= now) deliver_from_master(call_master([&] { return node->tick(now); }));
    }

    // The bus key, tagging as module k's MAC, and a nonce seed of its own (the daemon draws one
    // at random; here every node, spares included, gets a different one).
    void give_key(moduled::NodeOptions& no, std::size_t k) {
        no.auth = options_.auth;
        no.identity = module_mac(k);
        no.identity_size = 6;
        no.nonce_seed.fill(static_cast<std::uint8_t>(++nodes_keyed_));
        no.nonce_seed[0] = static_cast<std::uint8_t>(k);
        no.group_tag_memo = &group_tags;  // one thread steps them all, as vdc-moduled's host
    }

    RobotDescription robot_;
    master::MasterOptions options_;
    bool modules_have_key_ = true;
    std::size_t nodes_keyed_ = 0;
    drv::Address group_;
    double dt_ = 1e-3;
    std::vector<std::unique_ptr<std::string>> texts_;
    std::vector<moduled::NodeIdentity> identities_;
    std::vector<std::unique_ptr<moduled::NodeIdentity>> spare_identities_;
    std::multimap<std::pair<std::int64_t, std::uint64_t>, Delivery> queue_;
    std::uint64_t seq_ = 0;
    std::uint64_t started_cycles_ = 0;
    std::array<moduled::ReplyFrame, moduled::kMaxRepliesPerCall> replies_{};
};

}  // namespace vdc::test
