#pragma once
/// A node of the topometric map (paper III-B): where the robot was, by odometry, when a teach
/// frame was stored. The localiser and the controllers need only this; frames live beside it.

#include <cstdint>

#include "evtr/common/pose.hpp"
#include "evtr/common/time.hpp"

namespace evtr {

/// Whether a node is an ordinary step along the route or a turning node.
enum class NodeKind : std::uint8_t {
  normal,   ///< stored after moving Delta_d
  turning,  ///< closer than half a step to the previous node (an in-place turn): no lookahead, no correction
};

/// One map node: id (0-based, in route order), time and odometry pose at the teach.
struct MapNode {
  std::uint32_t id = 0;        ///< index in the route
  TimeUs t_us = 0;             ///< teach time of the frame
  Pose2 T_odom_base;           ///< odometry pose of the base when the frame was stored
  NodeKind kind = NodeKind::normal;  ///< normal or turning
};

}  // namespace evtr
