// This build has no OpenEB (CMake did not find it, or EVTR_WITH_OPENEB=OFF): choosing the camera
// says so in one line (docs/hardware.md, "OpenEB").
#include "evtr/hw/evk4/camera.hpp"

namespace evtr::evk4 {

namespace {
Error without_openeb() { return Error{ErrorCode::unsupported, "built without OpenEB (see docs/hardware.md)"}; }
}  // namespace

bool built_with_openeb() noexcept { return false; }

std::string openeb_version() { return {}; }

Result<std::vector<CameraInfo>> list_cameras() { return std::unexpected(without_openeb()); }

Result<std::unique_ptr<CameraDevice>> open_openeb_camera(const std::string&, const CameraSettings&, const Biases&) {
  return std::unexpected(without_openeb());
}

}  // namespace evtr::evk4
