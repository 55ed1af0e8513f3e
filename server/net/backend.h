#pragma once
// The net module's only view of the rest of the server: a small hand-off interface that the
// pipeline side implements. Every method is called from the lws service thread and must not
// block on frame processing (return the latest value already made).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "base/encoded_image.h"

namespace rovdepth::net {

// One encoded image, shared read-only by every client that sends it: the pipeline's own type, so
// that no image is copied between the two. A new `sequence` means a new image.
using EncodedImage = rovdepth::EncodedImage;

enum class SnapshotKind { kOverlay, kDistance };

class Backend {
 public:
  virtual ~Backend() = default;
  // Latest overlay JPEG, or nullptr before the first frame.
  virtual std::shared_ptr<const EncodedImage> LatestOverlayJpeg() = 0;
  // Latest per-pixel distance from the tool, 16-bit PNG in millimetres (0 = no data), aligned
  // with the overlay; nullptr before the first one was asked for and made.
  virtual std::shared_ptr<const EncodedImage> LatestDistancePng() = 0;
  // The /api/v1/status document (see shared/status.schema.json).
  virtual nlohmann::json Status() = 0;
  // How many clients watch the overlay stream, so nothing is encoded for nobody.
  virtual void SetOverlayViewers(int count) = 0;
  // Asks for a snapshot of `kind`: make the overlay JPEG of a frame captured after this call, or
  // the distance PNG of the newest frame measured (if none was measured since the last PNG, of
  // the next one), even when nobody watches the stream, and call `wake` when it is the latest.
  // Calls made before it is ready count as one request. The server calls it for each
  // /api/v1/snapshot/* request that has no fresh image to answer with, and waits for a newer
  // sequence (ServerOptions::snapshot_timeout_ms).
  virtual void RequestSnapshot(SnapshotKind kind) = 0;
  // Called by the server once, before it starts: `wake` may be called from any thread to say
  // that a new frame is available (it calls lws_cancel_service). It stays safe to call after the
  // server is gone (it then does nothing), so the backend may keep it.
  virtual void SetWakeCallback(std::function<void()> wake) = 0;
};

}  // namespace rovdepth::net
