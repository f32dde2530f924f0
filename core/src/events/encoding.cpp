// Names of encodings and what file extensions imply.

#include <algorithm>
#include <cctype>
#include <string>

#include "evtr/events/event_source.hpp"
#include "evtr/events/file_writer.hpp"

namespace evtr {

std::string_view to_string(Encoding e) noexcept {
  switch (e) {
    case Encoding::evt2: return "EVT2.0";
    case Encoding::evt21: return "EVT2.1";
    case Encoding::evt21_legacy: return "EVT2.1-legacy";
    case Encoding::evt3: return "EVT3.0";
    case Encoding::dat: return "DAT";
    case Encoding::csv: return "CSV";
  }
  return "unknown";
}

Result<Encoding> encoding_from_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); });
  if (ext == ".raw") return Encoding::evt3;
  if (ext == ".dat") return Encoding::dat;
  if (ext == ".csv" || ext == ".txt") return Encoding::csv;
  return fail(ErrorCode::unsupported, path.string() + ": unknown extension '" + ext +
                                          "' (expected .raw, .dat, .csv or .txt)");
}

}  // namespace evtr
