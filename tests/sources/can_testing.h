#pragma once
// Frames for the CAN tests: a struct can_frame from an id and bytes, and a CiA 406 position in
// TPDO1 of a node (UNSIGNED32, little-endian).

#include <linux/can.h>

#include <cstdint>
#include <initializer_list>

namespace rovdepth::sources::testing {

inline can_frame Frame(canid_t id, std::initializer_list<uint8_t> data) {
  can_frame frame{};
  frame.can_id = id;
  frame.len = static_cast<uint8_t>(data.size());
  size_t i = 0;
  for (uint8_t byte : data) frame.data[i++] = byte;
  return frame;
}

inline can_frame Position(int node, uint32_t counts) {
  return Frame(0x180 + static_cast<canid_t>(node),
               {static_cast<uint8_t>(counts), static_cast<uint8_t>(counts >> 8),
                static_cast<uint8_t>(counts >> 16), static_cast<uint8_t>(counts >> 24)});
}

}  // namespace rovdepth::sources::testing
