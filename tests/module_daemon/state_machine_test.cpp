// The transition table of the module life cycle (docs/module-daemon.md, "States"): every allowed and refused move.
#include <gtest/gtest.h>

#include "vdcbus/module_daemon/state_machine.hpp"

using namespace vdc::moduled;

TEST(StateMachine, BootDiscoverConfigureEnable) {
    StateMachine sm;
    EXPECT_EQ(sm.state(), State::boot);
    EXPECT_FALSE(sm.apply(Event::enable).accepted);  // no torque before configured
    EXPECT_TRUE(sm.apply(Event::discovery).changed());
    EXPECT_EQ(sm.state(), State::discovered);
    EXPECT_FALSE(sm.apply(Event::reset).accepted);
    EXPECT_TRUE(sm.apply(Event::configure).changed());
    EXPECT_EQ(sm.state(), State::configured);
    EXPECT_TRUE(sm.apply(Event::enable).changed());
    EXPECT_EQ(sm.state(), State::enabled);
    EXPECT_FALSE(sm.apply(Event::configure).accepted);  // not while running
    EXPECT_EQ(sm.state(), State::enabled);
}

TEST(StateMachine, StopAndDisableGoBackToConfigured) {
    for (Event e : {Event::stop, Event::disable}) {
        StateMachine sm;
        sm.apply(Event::configure);
        sm.apply(Event::enable);
        const Transition t = sm.apply(e);
        EXPECT_TRUE(t.accepted);
        EXPECT_EQ(t.from, State::enabled);
        EXPECT_EQ(t.to, State::configured);
    }
}

TEST(StateMachine, FaultOnlyLeftByReset) {
    StateMachine sm;
    sm.apply(Event::configure);
    sm.apply(Event::enable);
    EXPECT_EQ(sm.apply(Event::fault_raised).to, State::fault);
    EXPECT_FALSE(sm.apply(Event::enable).accepted);
    EXPECT_FALSE(sm.apply(Event::configure).accepted);
    EXPECT_TRUE(sm.apply(Event::stop).accepted);  // accepted, stays in fault
    EXPECT_EQ(sm.state(), State::fault);
    EXPECT_EQ(sm.apply(Event::reset).to, State::configured);
}

TEST(StateMachine, WireStates) {
    EXPECT_EQ(wire_state(State::boot), vdc::proto::ModuleState::unconfigured);
    EXPECT_EQ(wire_state(State::discovered), vdc::proto::ModuleState::unconfigured);
    EXPECT_EQ(wire_state(State::configured), vdc::proto::ModuleState::configured);
    EXPECT_EQ(wire_state(State::enabled), vdc::proto::ModuleState::enabled);
    EXPECT_EQ(wire_state(State::fault), vdc::proto::ModuleState::fault);
}
