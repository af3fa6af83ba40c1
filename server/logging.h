// deformd's log output on stderr: human text lines or JSON lines (--log-format).
#pragma once

#include "server/options.h"

namespace deform::server {

/// Makes the default spdlog logger write to stderr at `log.level`, as `log.format`:
///   text: YYYY-MM-DDTHH:MM:SS.mmm info message        (coloured on a terminal)
///   json: {"time":"YYYY-MM-DDTHH:MM:SS.mmmZ","level":"info","logger":"deformd","thread":N,
///          "message":"..."}  one object per line, the time in UTC, the message JSON-escaped
///          (invalid UTF-8 replaced by U+FFFD), so that every line parses as JSON.
void configure_logging(const LogOptions& log);

}  // namespace deform::server
