// The mission state machine: every (state, event) pair against the table of allowed transitions.

#include <gtest/gtest.h>

#include <map>
#include <utility>

#include "evtr/repeat/mission.hpp"

namespace evtr {
namespace {

using S = MissionState;
using E = MissionEvent;

// The allowed transitions, written out independently of the implementation's switch.
const std::map<std::pair<S, E>, S>& allowed() {
  static const std::map<std::pair<S, E>, S> table = [] {
    std::map<std::pair<S, E>, S> t{
        {{S::idle, E::start_teach}, S::teaching},       {{S::idle, E::start_repeat}, S::localising},
        {{S::teaching, E::stop_teach}, S::idle},        {{S::teaching, E::abort}, S::idle},
        {{S::localising, E::localised}, S::repeating},  {{S::localising, E::not_localised}, S::idle},
        {{S::localising, E::abort}, S::idle},           {{S::repeating, E::pause}, S::paused},
        {{S::repeating, E::lost}, S::lost},             {{S::repeating, E::reached_end}, S::finished},
        {{S::repeating, E::abort}, S::idle},            {{S::paused, E::resume}, S::repeating},
        {{S::paused, E::abort}, S::idle},               {{S::lost, E::resume}, S::localising},
        {{S::lost, E::abort}, S::idle},                 {{S::finished, E::reset}, S::idle},
        {{S::finished, E::abort}, S::idle},             {{S::finished, E::start_repeat}, S::localising},
        {{S::finished, E::start_teach}, S::teaching},   {{S::estop, E::reset}, S::idle},
    };
    t[{S::fault, E::reset}] = S::idle;
    for (int s = 0; s < kMissionStates; ++s) {
      t[{static_cast<S>(s), E::estop}] = S::estop;
      if (static_cast<S>(s) != S::estop) t[{static_cast<S>(s), E::fault}] = S::fault;
    }
    return t;
  }();
  return table;
}

TEST(Mission, EveryTransitionMatchesTheTable) {
  int allowed_count = 0;
  for (int s = 0; s < kMissionStates; ++s)
    for (int e = 0; e < kMissionEvents; ++e) {
      const auto from = static_cast<S>(s);
      const auto event = static_cast<E>(e);
      S to{};
      const bool ok = mission_transition(from, event, to);
      const auto it = allowed().find({from, event});
      ASSERT_EQ(ok, it != allowed().end()) << to_string(from) << " + " << to_string(event);
      if (ok) {
        EXPECT_EQ(to, it->second) << to_string(from) << " + " << to_string(event);
        ++allowed_count;
      }
    }
  EXPECT_EQ(allowed_count, 38);
}

// Drives a Mission into `target` along allowed transitions.
Mission in_state(S target) {
  Mission m;
  auto go = [&](std::initializer_list<E> events) {
    for (E e : events) EXPECT_TRUE(m.handle(e).has_value());
  };
  switch (target) {
    case S::idle: break;
    case S::teaching: go({E::start_teach}); break;
    case S::localising: go({E::start_repeat}); break;
    case S::repeating: go({E::start_repeat, E::localised}); break;
    case S::paused: go({E::start_repeat, E::localised, E::pause}); break;
    case S::lost: go({E::start_repeat, E::localised, E::lost}); break;
    case S::finished: go({E::start_repeat, E::localised, E::reached_end}); break;
    case S::estop: go({E::estop}); break;
    case S::fault: go({E::start_repeat, E::localised, E::fault}); break;
  }
  EXPECT_EQ(m.state(), target);
  return m;
}

TEST(Mission, HandleAppliesOrRefusesWithoutChangingState) {
  for (int s = 0; s < kMissionStates; ++s)
    for (int e = 0; e < kMissionEvents; ++e) {
      Mission m = in_state(static_cast<S>(s));
      const auto event = static_cast<E>(e);
      const auto it = allowed().find({m.state(), event});
      auto r = m.handle(event);
      if (it == allowed().end()) {
        ASSERT_FALSE(r.has_value());
        EXPECT_EQ(r.error().code, ErrorCode::state);
        EXPECT_NE(r.error().message.find(to_string(event)), std::string::npos) << r.error().message;
        EXPECT_EQ(m.state(), static_cast<S>(s));
      } else {
        ASSERT_TRUE(r.has_value());
        EXPECT_EQ(*r, it->second);
        EXPECT_EQ(m.state(), it->second);
      }
    }
}

TEST(Mission, EStopLatchesUntilReset) {
  Mission m = in_state(S::repeating);
  ASSERT_TRUE(m.handle(E::estop).has_value());
  for (E e : {E::resume, E::start_repeat, E::start_teach, E::abort, E::localised, E::pause})
    EXPECT_FALSE(m.handle(e).has_value());
  EXPECT_TRUE(m.handle(E::estop).has_value());
  EXPECT_EQ(m.state(), S::estop);
  ASSERT_TRUE(m.handle(E::reset).has_value());
  EXPECT_EQ(m.state(), S::idle);
}

TEST(Mission, AFaultLatchesUntilReset) {
  Mission m = in_state(S::repeating);
  ASSERT_TRUE(m.handle(E::fault).has_value());
  for (E e : {E::resume, E::start_repeat, E::start_teach, E::abort, E::localised, E::pause})
    EXPECT_FALSE(m.handle(e).has_value());
  EXPECT_EQ(m.state(), S::fault);
  ASSERT_TRUE(m.handle(E::reset).has_value());
  EXPECT_EQ(m.state(), S::idle);
  // An e-stop is not turned into a fault.
  Mission e = in_state(S::estop);
  EXPECT_FALSE(e.handle(E::fault).has_value());
  EXPECT_EQ(e.state(), S::estop);
}

TEST(Mission, Names) {
  EXPECT_EQ(to_string(S::localising), "localising");
  EXPECT_EQ(to_string(E::reached_end), "reached_end");
}

}  // namespace
}  // namespace evtr
