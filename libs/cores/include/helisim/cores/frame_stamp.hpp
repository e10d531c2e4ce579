#pragma once
/// @file frame_stamp.hpp
/// The stamp of frame k: its number, t_k = k dt, and the frame of the sample's vectors (idl/stamp.idl).
#include "stamp.h"

namespace helisim::runtime {

inline helisim_msg_Stamp stamp(unsigned long long frame, double dt_s, helisim_msg_FrameId id) {
  helisim_msg_Stamp s{};
  s.frame = frame;
  s.sim_time_s = static_cast<double>(frame) * dt_s;
  s.frame_id = id;
  return s;
}

}  // namespace helisim::runtime
