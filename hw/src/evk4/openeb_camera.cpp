// The EVK4 through OpenEB (built when CMake finds it: EVTR_WITH_OPENEB). Only OpenEB's documented
// public API: Metavision::Camera, its CD callback, its runtime error and status callbacks, and
// the HAL facilities I_LL_Biases, I_ROI and I_ErcModule. Compiled against OpenEB 5.1.1
// (docs/hardware.md, "OpenEB").
#include <atomic>
#include <exception>
#include <vector>

#include <fmt/format.h>
#include <metavision/hal/facilities/i_erc_module.h>
#include <metavision/hal/facilities/i_geometry.h>
#include <metavision/hal/facilities/i_ll_biases.h>
#include <metavision/hal/facilities/i_roi.h>
#include <metavision/sdk/base/events/event_cd.h>
#include <metavision/sdk/stream/camera.h>
#include <metavision/sdk/stream/camera_exception.h>
#include <metavision/sdk/version.h>

#include "evtr/hw/evk4/camera.hpp"

namespace evtr::evk4 {

namespace {

Error openeb_error(const std::string& what, const std::exception& e) { return Error{ErrorCode::io, what + ": " + e.what()}; }

class OpenEbCamera final : public CameraDevice {
 public:
  OpenEbCamera(Metavision::Camera camera, CameraInfo info) : camera_(std::move(camera)), info_(std::move(info)) {}
  ~OpenEbCamera() override { stop(); }

  const CameraInfo& info() const noexcept override { return info_; }

  Result<void> start(OnEvents on_events, OnError on_error) override {
    try {
      camera_.cd().add_callback([this, on_events](const Metavision::EventCD* begin, const Metavision::EventCD* end) {
        batch_.resize(static_cast<std::size_t>(end - begin));
        for (std::size_t i = 0; begin + i != end; ++i) {
          const Metavision::EventCD& e = begin[i];
          batch_[i] = Event{static_cast<TimeUs>(e.t), e.x, e.y, static_cast<std::uint8_t>(e.p > 0 ? 1 : 0)};
        }
        on_events(batch_);
      });
      camera_.add_runtime_error_callback([this, on_error](const Metavision::CameraException& e) {
        if (!gone_.exchange(true)) on_error(e.what());
      });
      camera_.add_status_change_callback([this, on_error](const Metavision::CameraStatus& s) {
        // Stopped without stop(): the device went away (unplugged, its USB link reset).
        if (s == Metavision::CameraStatus::STOPPED && !stopping_.load() && !gone_.exchange(true)) on_error("the camera stopped streaming");
      });
      if (!camera_.start()) return fail(ErrorCode::io, fmt::format("evk4 {}: the camera would not start", info_.serial));
    } catch (const Metavision::CameraException& e) {
      return std::unexpected(openeb_error("evk4 " + info_.serial + ": starting", e));
    }
    return {};
  }

  void stop() noexcept override {
    if (stopping_.exchange(true)) return;
    try {
      camera_.stop();
    } catch (const std::exception&) {  // a camera already gone cannot be stopped: nothing to do
    }
  }

 private:
  Metavision::Camera camera_;
  CameraInfo info_;
  std::vector<Event> batch_;  // the SDK's thread's
  std::atomic<bool> stopping_{false}, gone_{false};
};

// Sets what the config asks for, or names what the device refused.
Result<void> apply(Metavision::Camera& camera, const CameraSettings& settings, const Biases& biases) {
  auto* ll = camera.get_device().get_facility<Metavision::I_LL_Biases>();
  if (ll == nullptr) return fail(ErrorCode::unsupported, "this camera has no bias control (not an IMX636?)");
  const std::pair<const char*, int> values[] = {{"bias_diff_on", biases.diff_on}, {"bias_diff_off", biases.diff_off},
                                                {"bias_fo", biases.fo},           {"bias_hpf", biases.hpf},
                                                {"bias_refr", biases.refr}};
  for (const auto& [name, value] : values)
    if (!ll->set(name, value)) return fail(ErrorCode::invalid_argument, fmt::format("the camera refused {} = {}", name, value));
  if (settings.roi()) {
    auto* roi = camera.get_device().get_facility<Metavision::I_ROI>();
    if (roi == nullptr) return fail(ErrorCode::unsupported, "camera.roi: this camera has no region of interest");
    if (!roi->set_mode(Metavision::I_ROI::Mode::ROI) ||
        !roi->set_window(Metavision::I_ROI::Window(settings.roi_x, settings.roi_y, settings.roi_width, settings.roi_height)) ||
        !roi->enable(true))
      return fail(ErrorCode::invalid_argument, "camera.roi: the camera refused the window");
  }
  if (settings.erc_mev_s > 0.0) {
    auto* erc = camera.get_device().get_facility<Metavision::I_ErcModule>();
    if (erc == nullptr) return fail(ErrorCode::unsupported, "camera.erc_mev_s: this camera has no event rate control");
    const auto rate = static_cast<std::uint32_t>(settings.erc_mev_s * 1e6);
    if (!erc->set_cd_event_rate(rate) || !erc->enable(true))
      return fail(ErrorCode::invalid_argument, fmt::format("camera.erc_mev_s: the camera refused {} ev/s (it takes {} to {})", rate,
                                                           erc->get_min_supported_cd_event_rate(), erc->get_max_supported_cd_event_rate()));
  }
  return {};
}

CameraInfo info_of(const Metavision::Camera& camera) {
  const Metavision::CameraConfiguration& c = camera.get_camera_configuration();
  CameraInfo info{c.serial_number, c.firmware_version, c.integrator, c.plugin_name, kImx636Geometry};
  info.geometry = {camera.geometry().get_width(), camera.geometry().get_height()};
  return info;
}

}  // namespace

bool built_with_openeb() noexcept { return true; }

std::string openeb_version() {
  return fmt::format("{}.{}.{}", METAVISION_SDK_VERSION_MAJOR, METAVISION_SDK_VERSION_MINOR, METAVISION_SDK_VERSION_PATCH);
}

Result<std::vector<CameraInfo>> list_cameras() {
  std::vector<CameraInfo> out;
  try {
    for (const auto& [type, serials] : Metavision::Camera::list_online_sources())
      for (const std::string& serial : serials) {
        try {
          out.push_back(info_of(Metavision::Camera::from_serial(serial)));
        } catch (const Metavision::CameraException& e) {  // listed but busy (another program has it)
          out.push_back(CameraInfo{serial, std::string("cannot open: ") + e.what(), "", "", kImx636Geometry});
        }
      }
  } catch (const Metavision::CameraException& e) {
    return std::unexpected(openeb_error("listing cameras", e));
  }
  return out;
}

Result<std::unique_ptr<CameraDevice>> open_openeb_camera(const std::string& serial, const CameraSettings& settings, const Biases& biases) {
  const std::string which = serial.empty() ? std::string("evk4") : "evk4:" + serial;
  try {
    Metavision::Camera camera = serial.empty() ? Metavision::Camera::from_first_available() : Metavision::Camera::from_serial(serial);
    CameraInfo info = info_of(camera);
    if (auto ok = apply(camera, settings, biases); !ok)
      return fail(ok.error().code, fmt::format("{} ({}): {}", which, info.serial, ok.error().message));
    return std::unique_ptr<CameraDevice>(new OpenEbCamera(std::move(camera), std::move(info)));
  } catch (const Metavision::CameraException& e) {
    return fail(ErrorCode::not_found, fmt::format("{}: no camera ({})", which, e.what()));
  }
}

}  // namespace evtr::evk4
