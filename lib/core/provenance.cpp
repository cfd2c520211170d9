#include "core/provenance.h"

#include <cstdlib>
#include <ctime>

#include "robus_version.h"

namespace robus {
namespace {
Provenance g_provenance{"robus", ROBUS_VERSION, "", "", ""};
}

nlohmann::json Provenance::to_json() const {
  nlohmann::json j{{"tool", tool}, {"version", version}, {"command_line", command_line}, {"created_utc", created_utc}};
  if (!not_reproducible_because.empty()) {
    j["reproducible"] = false;
    j["not_reproducible_because"] = not_reproducible_because;
  }
  return j;
}

Provenance Provenance::from_json(const nlohmann::json& j) {
  Provenance p;
  p.tool = j.value("tool", "");
  p.version = j.value("version", "");
  p.command_line = j.value("command_line", "");
  p.created_utc = j.value("created_utc", "");
  p.not_reproducible_because = j.value("not_reproducible_because", "");
  return p;
}

const Provenance& provenance() {
  if (g_provenance.created_utc.empty()) g_provenance.created_utc = utc_now_iso8601();
  return g_provenance;
}

void set_provenance(const std::string& tool, const std::vector<std::string>& argv) {
  g_provenance.tool = tool;
  g_provenance.version = ROBUS_VERSION;
  std::string cmd;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    if (i) cmd += ' ';
    cmd += shell_quote(argv[i]);
  }
  g_provenance.command_line = cmd;
  g_provenance.created_utc = utc_now_iso8601();
}

void mark_not_reproducible(const std::string& because) {
  if (g_provenance.created_utc.empty()) g_provenance.created_utc = utc_now_iso8601();
  g_provenance.not_reproducible_because = because;
}

std::string shell_quote(const std::string& arg) {
  if (!arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789-_./=:,+@%") == std::string::npos)
    return arg;
  std::string out = "'";
  for (char c : arg) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

std::string utc_now_iso8601() {
  // SOURCE_DATE_EPOCH (reproducible-builds.org) pins the time, so that runs with the same
  // inputs and seed give byte-identical files.
  std::time_t now = std::time(nullptr);
  if (const char* sde = std::getenv("SOURCE_DATE_EPOCH")) {
    char* end = nullptr;
    const long long v = std::strtoll(sde, &end, 10);
    if (end && *end == '\0' && v >= 0) now = static_cast<std::time_t>(v);
  }
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace robus
