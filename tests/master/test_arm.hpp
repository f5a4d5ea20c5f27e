// An in-test arm for the master's tests: module responders on LoopbackBus endpoints (one
// thread each, speaking the module side of the protocol with vdc::required_net_force and
// vdc::joint_control_torque) and a lock-step rigid-body plant (KDL forward dynamics of the
// same descriptors plus the drive terms), stepped once every module's torque of a cycle arrived.
#pragma once
#include <atomic>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Dense>
#include <kdl/chaindynparam.hpp>

#include "vdcbus/core/module_law.hpp"
#include "vdcbus/drivers/loopback.hpp"
#include "vdcbus/master/baseline_laws.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::test {

class Plant {
public:
    Plant(const RobotDescription& r, double dt)
        : desc_(r.modules), chain_(master::kdl_chain_of(r.modules, r.base_mount)),
          dyn_(chain_, KDL::Vector(r.gravity.x(), r.gravity.y(), r.gravity.z())), dt_(dt), n_(r.modules.size()),
          q_(n_, 0.0), qd_(n_, 0.0), tau_(n_, 0.0), got_(n_, false) {}

    void read(std::size_t k, double& q, double& qd) {
        std::lock_guard l(mu_);
        q = q_[k];
        qd = qd_[k];
    }
    void set_initial(std::size_t k, double q) {
        std::lock_guard l(mu_);
        q_[k] = q;
    }
    // Lock step: integrate one period once all n torques are in.
    void command(std::size_t k, double tau) {
        std::lock_guard l(mu_);
        tau_[k] = tau;
        got_[k] = true;
        for (bool g : got_)
            if (!g) return;
        std::fill(got_.begin(), got_.end(), false);
        step();
        ++steps_;
    }
    std::uint64_t steps() {
        std::lock_guard l(mu_);
        return steps_;
    }

private:
    void step() {
        const unsigned n = static_cast<unsigned>(n_);
        KDL::JntArray q(n), qd(n), c(n), g(n);
        KDL::JntSpaceInertiaMatrix M(n);
        for (unsigned i = 0; i < n; ++i) {
            q(i) = q_[i];
            qd(i) = qd_[i];
        }
        dyn_.JntToMass(q, M);
        dyn_.JntToCoriolis(q, qd, c);
        dyn_.JntToGravity(q, g);
        Eigen::MatrixXd A = M.data;
        Eigen::VectorXd rhs(n);
        for (unsigned i = 0; i < n; ++i) {
            const Drive& d = desc_[i].drive;
            A(i, i) += d.rotor_inertia;
            const double sgn = (qd_[i] > 0) - (qd_[i] < 0);
            rhs(i) = tau_[i] - c(i) - g(i) - d.coulomb * sgn - d.viscous * qd_[i] - d.offset;
        }
        const Eigen::VectorXd qdd = A.ldlt().solve(rhs);
        for (unsigned i = 0; i < n; ++i) {  // semi-implicit Euler
            qd_[i] += qdd(i) * dt_;
            q_[i] += qd_[i] * dt_;
        }
    }
    std::vector<ModuleDescriptor> desc_;
    KDL::Chain chain_;
    KDL::ChainDynParam dyn_;
    double dt_;
    std::size_t n_;
    std::mutex mu_;
    std::vector<double> q_, qd_, tau_;
    std::vector<bool> got_;
    std::uint64_t steps_ = 0;
};

class TestModule {
public:
    TestModule(drv::LoopbackEndpoint& ep, const RobotDescription& r, std::size_t index, Plant& plant, bool torque_mode)
        : ep_(ep), desc_(r.modules[index]), text_(module_to_yaml(desc_)), index_(index), plant_(plant),
          torque_mode_(torque_mode), gains_(r.control) {}
    ~TestModule() { stop(); }
    void start() { thread_ = std::thread([this] { loop(); }); }
    void stop() {
        quit_ = true;
        if (thread_.joinable()) thread_.join();
    }
    std::atomic<bool> silent{false};  // stop answering anything (a module lost from the bus)
    std::atomic<int> state{0};        // proto::ModuleState
    // The D value of the last cycle this module acted on, and that cycle's counter.
    double last_d() {
        std::lock_guard l(mu_);
        return last_d_;
    }
    std::uint32_t last_d_cycle() {
        std::lock_guard l(mu_);
        return last_d_cycle_;
    }

private:
    void reply(const drv::MacAddress& to, const proto::Encoded& e) {
        if (e.ok()) ep_.send(drv::Address{to, 0}, std::span<const std::uint8_t>(tx_.data(), e.length));
    }
    void status(const drv::MacAddress& to, proto::ReportReason reason, proto::ReportResult result) {
        proto::StatusReport s;
        s.state = static_cast<proto::ModuleState>(state.load());
        s.reason = reason;
        s.result = result;
        reply(to, proto::encode_status_report(tx_, {cycle_, session_, static_cast<std::uint16_t>(state.load())},
                                              cfg_.profile, address_, s));
    }
    void loop() {
        std::array<std::uint8_t, 1600> rx{};
        while (!quit_) {
            drv::Received info;
            if (ep_.receive(rx, rt::now_ns() + 20'000'000, info) != drv::Status::ok) continue;
            if (silent) continue;
            handle(std::span<const std::uint8_t>(rx.data(), info.length), info.source.mac);
        }
    }
    void handle(std::span<const std::uint8_t> msg, const drv::MacAddress& src) {
        const auto v = proto::decode_message(msg);
        if (!v.ok()) return;
        using proto::MsgType;
        switch (v.value.header.type) {
            case MsgType::discovery_request: {
                proto::DiscoveryReply d;
                d.name = proto::fixed_text<32>(desc_.name.c_str());
                d.serial = proto::fixed_text<16>(("SN" + std::to_string(index_)).c_str());
                d.descriptor_length = static_cast<std::uint32_t>(text_.size());
                d.profiles = proto::kProfileCompact16Bit | proto::kProfileFull32Bit;
                reply(src, proto::encode_discovery_reply(tx_, {}, cfg_.profile, address_, d));
                break;
            }
            case MsgType::descriptor_read_request: {
                const auto r = proto::decode_descriptor_read_request(msg);
                if (!r.ok() || r.value.body.offset > text_.size()) return;
                const std::size_t len = std::min<std::size_t>(r.value.body.length, text_.size() - r.value.body.offset);
                const auto* p = reinterpret_cast<const std::uint8_t*>(text_.data()) + r.value.body.offset;
                reply(src, proto::encode_descriptor_read_reply(tx_, {}, cfg_.profile, address_,
                                                               {r.value.body.offset, static_cast<std::uint32_t>(text_.size()),
                                                                std::span<const std::uint8_t>(p, len)}));
                break;
            }
            case MsgType::configure: {
                const auto r = proto::decode_configure(msg);
                if (!r.ok()) return;
                address_ = r.value.body.address;
                session_ = r.value.body.session;
                cfg_.profile = r.value.body.profile;
                cfg_.scales = r.value.body.scales;
                dt_ = 1.0 / r.value.body.cycle_rate_hz;
                model_ = make_module_model(desc_, gains_);
                data_ = make_module_data(model_, dt_);
                master_ = src;
                state = static_cast<int>(proto::ModuleState::configured);
                status(src, proto::ReportReason::configure_reply, proto::ReportResult::accepted);
                break;
            }
            case MsgType::state_command: {
                const auto r = proto::decode_state_command(msg);
                if (!r.ok()) return;
                using C = proto::StateCommandCode;
                const C c = r.value.body;
                state = static_cast<int>(c == C::enable ? proto::ModuleState::enabled
                                         : c == C::stop ? proto::ModuleState::stopped
                                                        : proto::ModuleState::configured);
                status(src, proto::ReportReason::state_command_reply, proto::ReportResult::accepted);
                break;
            }
            case MsgType::a_request: {
                const auto r = proto::decode_a_request(msg, cfg_);
                if (!r.ok() || r.value.header.session != session_) return;
                cycle_ = r.value.header.cycle;
                plant_.read(index_, q_, qd_);
                const CommA a{q_, cfg_.profile == proto::Profile::full32, qd_};
                reply(master_, proto::encode_a_reply(tx_, cfg_, {cycle_, session_, 2}, address_, proto::kPkgEnabled, a));
                break;
            }
            case MsgType::b: {
                if (torque_mode_) return;
                const auto r = proto::decode_b_for(msg, cfg_, address_);
                if (!r.ok() || r.value.header.cycle != cycle_) return;
                const CommC c = required_net_force(model_, data_, q_, qd_, r.value.value, dt_);
                reply(master_, proto::encode_c_reply(tx_, cfg_, {cycle_, session_, 2}, address_, proto::kPkgEnabled, c));
                break;
            }
            case MsgType::d: {
                const auto r = proto::decode_d_for(msg, cfg_, address_);
                if (!r.ok() || r.value.header.cycle != cycle_) return;
                const double d = r.value.value.projection_torque;
                const double tau = torque_mode_ ? d : joint_control_torque(model_, data_, r.value.value, dt_);
                {
                    std::lock_guard l(mu_);
                    last_d_ = d;
                    last_d_cycle_ = cycle_;
                }
                const bool on = state.load() == static_cast<int>(proto::ModuleState::enabled);
                plant_.command(index_, on ? std::clamp(tau, -desc_.limits.torque, desc_.limits.torque) : 0.0);
                break;
            }
            default: break;
        }
    }

    drv::LoopbackEndpoint& ep_;
    ModuleDescriptor desc_;
    std::string text_;
    std::size_t index_;
    Plant& plant_;
    bool torque_mode_;
    ControlGains gains_;
    std::thread thread_;
    std::atomic<bool> quit_{false};
    std::array<std::uint8_t, 1600> tx_{};
    proto::ProtocolConfig cfg_;
    std::uint8_t address_ = 0;
    std::uint16_t session_ = 0;
    std::uint32_t cycle_ = 0;
    double dt_ = 1e-3;
    ModuleModel model_{};
    ModuleData data_{};
    drv::MacAddress master_{};
    double q_ = 0.0, qd_ = 0.0;
    std::mutex mu_;
    double last_d_ = 0.0;
    std::uint32_t last_d_cycle_ = 0;
};

// n modules of a robot on one LoopbackBus.
struct TestArm {
    TestArm(const RobotDescription& r, double dt, bool torque_mode)
        : bus(make_cfg(r.modules.size())), plant(r, dt) {
        for (std::size_t k = 0; k < r.modules.size(); ++k)
            modules.push_back(std::make_unique<TestModule>(bus.module(k), r, k, plant, torque_mode));
        for (auto& m : modules) m->start();
    }
    static drv::LoopbackConfig make_cfg(std::size_t n) {
        drv::LoopbackConfig c;
        c.modules = n;
        c.queue_capacity = 256;
        return c;
    }
    drv::Address group() const { return drv::Address{bus.group(), 0}; }
    drv::LoopbackBus bus;
    Plant plant;
    std::vector<std::unique_ptr<TestModule>> modules;
};

}  // namespace vdc::test
