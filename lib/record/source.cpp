#include "record/source.h"

#include "core/log.h"

namespace robus::record {

void RecordingContext::event(const std::string& source, const std::string& kind, const std::string& message) const {
  journal.event(clock.now(), source, kind, message);
  log::warn(source, ": ", message);
}

}  // namespace robus::record
