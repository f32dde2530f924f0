#pragma once
/// The EVK4 for the runtime (docs/hardware.md, "The EVK4"), in two parts:
/// - CameraDevice: an event camera that delivers CD events on a thread of its own. OpenEB's
///   Metavision::Camera is one (openeb_camera.cpp, built when CMake finds OpenEB); tests use fakes.
/// - LiveCamera: the runtime's camera side over a CameraDevice: its callback's batches go into a
///   bounded ring that counts what it refuses (PushedEventSource, DropRing's policy), their
///   timestamps onto the host's clock (CameraTimeSync), and a camera that goes away (unplugged)
///   is looked for again every second while the runtime, whose camera has gone silent, faults.

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"
#include "evtr/hw/clock.hpp"
#include "evtr/hw/evk4/settings.hpp"
#include "evtr/hw/evk4/time_sync.hpp"
#include "evtr/hw/pushed_event_source.hpp"

namespace evtr::evk4 {

/// What a camera says about itself.
struct CameraInfo {
  std::string serial;      ///< "00050423"
  std::string firmware;    ///< the firmware version it reports ("" when it does not)
  std::string integrator;  ///< "Prophesee"
  std::string plugin;      ///< OpenEB's plugin ("hal_plugin_imx636_evk4")
  Geometry geometry = kImx636Geometry;  ///< the sensor
};

/// An event camera on a thread of its own. Thread contract: the owner calls start(), stop() and
/// the destructor; the callbacks come on the device's thread, on_events with batches in time
/// order stamped in camera time, on_error once when the device is gone or failed (after it, no
/// more events come).
class CameraDevice {
 public:
  using OnEvents = std::function<void(std::span<const Event>)>;
  using OnError = std::function<void(const std::string&)>;

  virtual ~CameraDevice() = default;  ///< stops the device
  virtual const CameraInfo& info() const noexcept = 0;
  /// Starts streaming. Errors: the device would not start.
  virtual Result<void> start(OnEvents on_events, OnError on_error) = 0;
  /// Stops streaming; no callback comes after it returns.
  virtual void stop() noexcept = 0;
};

/// Opens a camera: by serial (empty: the first available) with the biases, ROI and ERC given
/// (checked already). Errors: no camera, or the device refused a setting (named).
using CameraOpener = std::function<Result<std::unique_ptr<CameraDevice>>(const std::string& serial, const CameraSettings& settings,
                                                                         const Biases& biases)>;

/// True when this build has OpenEB (CMake's EVTR_WITH_OPENEB found it).
bool built_with_openeb() noexcept;
/// OpenEB's version this build was compiled against ("" without OpenEB).
std::string openeb_version();
/// The cameras plugged in. Without OpenEB: the error "built without OpenEB (see docs/hardware.md)".
Result<std::vector<CameraInfo>> list_cameras();
/// OpenEB's camera as a CameraDevice (a CameraOpener). Without OpenEB: the same error.
Result<std::unique_ptr<CameraDevice>> open_openeb_camera(const std::string& serial, const CameraSettings& settings, const Biases& biases);

/// How a LiveCamera runs.
struct LiveCameraOptions {
  std::size_t capacity_events = std::size_t{1} << 22;  ///< the ring between the device and the runtime (4 M events, 0.2 s at 20 Mev/s)
  TimeUs retry_us = 1'000'000;  ///< an unplugged camera is looked for again this often
  TimeUs sync_window_us = 2'000'000;  ///< CameraTimeSync's window
};

/// The runtime's camera over a CameraDevice, on the host clock `clock`. Thread contract:
/// take_until() from one thread (the runtime's source thread); status(), dropped(), info() and
/// settings_in_force() from any.
class LiveCamera {
 public:
  /// Checks `settings`, reads its bias file, opens the camera with `opener` (`serial` empty: the
  /// first) and starts it. Errors: the settings (named), or the opener's.
  static Result<std::unique_ptr<LiveCamera>> open(CameraOpener opener, const std::string& serial, const CameraSettings& settings,
                                                  const Clock& clock, LiveCameraOptions options = {});
  ~LiveCamera();
  LiveCamera(const LiveCamera&) = delete;
  LiveCamera& operator=(const LiveCamera&) = delete;

  /// Appends to `out`, in time order and in host time, the events that happened up to t_us. A
  /// camera that went away is closed here and opened again every retry_us (its clock restarts).
  void take_until(TimeUs t_us, std::vector<Event>& out);

  /// "evk4 00050423: 20.1 Mev/s, 0 dropped" or "evk4 00050423: unplugged (why); looking for it every 1 s".
  std::string status() const;
  /// True while the camera streams.
  bool connected() const noexcept { return connected_.load(); }
  /// Events the ring refused (the runtime fell behind) since open().
  std::uint64_t dropped() const noexcept;
  /// The camera (as it said when last opened).
  CameraInfo info() const;
  /// The settings in force, as saved with the map (describe()).
  std::map<std::string, std::string> settings_in_force() const;
  /// Times the camera was opened again after going away.
  std::uint64_t reopened() const noexcept { return reopened_.load(); }

 private:
  LiveCamera(CameraOpener opener, std::string serial, CameraSettings settings, Biases biases, const Clock& clock, LiveCameraOptions options);
  Result<void> start_device();     // opens and starts the device (source thread, or open())
  void on_events(std::span<const Event> events);  // device thread
  void on_error(const std::string& why);          // device thread

  CameraOpener opener_;
  std::string serial_;
  CameraSettings settings_;
  Biases biases_;
  const Clock& clock_;
  LiveCameraOptions options_;
  std::unique_ptr<CameraDevice> device_;
  std::unique_ptr<hw::PushedEventSource> ring_;  // one per device run (a new one after a replug)
  CameraTimeSync sync_;                          // the device thread's
  std::vector<Event> mapped_;                    // the device thread's scratch
  std::vector<Event> pending_;                   // the source thread's: taken from the ring, after the last t_us asked for
  std::vector<Event> read_buf_;
  std::atomic<bool> connected_{false}, lost_{false};
  std::atomic<std::uint64_t> reopened_{0}, dropped_before_{0}, received_{0};
  TimeUs next_retry_us_ = 0;
  mutable std::mutex mutex_;  // guards info_, why_lost_, rate_*
  CameraInfo info_;
  std::string why_lost_;
  mutable TimeUs rate_t0_us_ = -1;  // the rate status() shows, over the last second or more
  mutable std::uint64_t rate_n0_ = 0;
  mutable double rate_ev_s_ = 0.0;
};

}  // namespace evtr::evk4
