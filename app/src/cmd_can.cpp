// evtr can decode LOG: a candump -l log of a Scout Mini's bus as protocol V2 messages, one line
// (or one JSON object) per frame. A bad line is reported with its number and the rest still decodes.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "evtr/hw/scout/candump.hpp"
#include "evtr/hw/scout/codec.hpp"
#include "evtr/hw/scout/fields.hpp"

namespace evtr::cli {

namespace {

using scout::BusError;
using scout::CanFrame;
using scout::Field;

// SocketCAN's error-frame flag, shown in a bus error's identifier as candump shows it.
constexpr std::uint32_t kErrorFrameFlag = 0x20000000;

struct CanDecodeOptions {
  std::string log;
  bool json = false;
};

struct Decoded {
  std::string id;
  std::string type;
  std::vector<Field> fields;
};

// Identifiers outside protocol V2 come out raw as "unknown"; a V2 frame that breaks its layout is an error.
Result<Decoded> decode_record(const scout::CandumpRecord& record) {
  if (const auto* bus = std::get_if<BusError>(&record.event))
    return Decoded{fmt::format("0x{:08X}", kErrorFrameFlag | bus->classes), "bus_error", scout::fields_of(*bus)};
  const auto& frame = std::get<CanFrame>(record.event);
  auto message = scout::decode(frame);
  if (message) return Decoded{scout::format_id(frame), std::string(scout::type_name(*message)), scout::fields_of(*message)};
  if (message.error().code == ErrorCode::unsupported)
    return Decoded{scout::format_id(frame), "unknown", scout::raw_fields(frame)};
  return std::unexpected(message.error());
}

nlohmann::ordered_json fields_json(const std::vector<Field>& fields) {
  auto j = nlohmann::ordered_json::object();
  for (const Field& f : fields) std::visit([&](const auto& value) { j[f.key] = value; }, f.value);
  return j;
}

void print(const scout::CandumpRecord& record, const Decoded& d, bool json) {
  if (json) {
    // Division, not to_seconds()'s multiplication, so that the printed seconds are the log's.
    const nlohmann::ordered_json j{{"t", static_cast<double>(record.t_us) / static_cast<double>(kUsPerSecond)},
                                   {"interface", record.interface},
                                   {"id", d.id},
                                   {"type", d.type},
                                   {"fields", fields_json(d.fields)}};
    std::puts(j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace).c_str());
    return;
  }
  const std::string fields = scout::format_fields(d.fields);
  fmt::print("{}.{:06} {} {} {}{}{}\n", record.t_us / kUsPerSecond, record.t_us % kUsPerSecond, record.interface, d.id,
             d.type, fields.empty() ? "" : ": ", fields);
}

int run_can_decode(const CanDecodeOptions& opt, const GlobalOptions& global) {
  auto config = effective_config(global);
  if (!config) return report(config.error());
  auto reader = scout::CandumpReader::open(opt.log);
  if (!reader) return report(reader.error());
  int status = 0;
  while (auto line = reader->next()) {
    if (!line->record) {
      status = report(line->record.error());
      continue;
    }
    auto decoded = decode_record(*line->record);
    if (!decoded) {
      status = report(Error{decoded.error().code, fmt::format("{}:{}: {}", opt.log, line->line_no, decoded.error().message)});
      continue;
    }
    print(*line->record, *decoded, opt.json);
  }
  return status;
}

}  // namespace

void register_can(CLI::App& app, Registry& registry) {
  auto* cmd = app.add_subcommand("can", "Scout Mini CAN bus tools");
  cmd->require_subcommand(1);
  auto opt = std::make_shared<CanDecodeOptions>();
  auto* decode = cmd->add_subcommand("decode", "Decode a candump -l log as Scout Mini protocol V2 messages");
  decode->add_option("LOG", opt->log, "candump -l log, lines like '(1700000000.123456) can0 221#01F4FF3800000000'")
      ->required();
  decode->add_flag("--json", opt->json, "print one JSON object per frame");
  decode->callback([opt, &registry] { registry.action = [opt, &registry] { return run_can_decode(*opt, registry.global); }; });
}

}  // namespace evtr::cli
