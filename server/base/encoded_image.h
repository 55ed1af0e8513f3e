#pragma once
// One encoded image (JPEG or PNG) as the pipeline publishes it and the network layer sends it:
// made once, shared read-only by every client, never copied.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace rovdepth {

// What the frame an image shows measured, sent with it (the MJPEG part and snapshot headers
// X-Nearest-Surface-mm, X-Nearest-Surface-Pixel, X-Frame-Size, X-Arm-Offset-ms), so that a viewer
// reads the distance of exactly the picture it shows. All of the frame shown: a banner refresh of
// a frozen frame carries that frame's values, and its X-Timestamp and X-Arm-Offset-ms say how old.
struct FrameMeasurement {
  int frame_width_px = 0;  // the full rectified frame; 0: unknown (no frame behind the image)
  int frame_height_px = 0;
  int image_width_px = 0;  // this image: smaller than the frame when a variant is scaled
  int image_height_px = 0;
  std::optional<double> nearest_surface_mm;                 // none without a pose or a reading
  std::optional<std::array<int, 2>> nearest_surface_pixel;  // [u, v] in the full frame
  std::optional<double> arm_offset_ms;  // |joint sample - capture|; none without joints
};

struct EncodedImage {
  std::vector<uint8_t> bytes;
  uint64_t sequence = 0;           // increases with every published image (banner refreshes too)
  uint64_t frame_sequence = 0;     // the stereo frame it shows (none for a placeholder)
  bool placeholder = false;        // a picture that stands in for a frame that was never measured
  int64_t capture_unix_us = 0;     // capture time of that stereo pair (wall clock)
  int64_t capture_steady_ns = 0;   // the same instant on the monotonic clock (for latency)
  uint64_t settings_revision = 0;  // of the settings the frame was processed with (issue 8)
  FrameMeasurement measurement;    // of that frame (empty for a placeholder)
};

}  // namespace rovdepth
