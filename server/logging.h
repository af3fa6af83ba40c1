// deformd's log output on stderr: human text lines or JSON lines (--log-format).
#pragma once

#include "server/options.h"

namespace deform::server {

/// Makes the default spdlog logger write to stderr at `log.level`, as `log.format`:
///   text: 2026-01-02T03:04:05.678 info message        (coloured on a terminal)
///   json: {"time":"2026-01-02T03:04:05.678Z","level":"info","logger":"deformd","thread":N,
///          "message":"..."}  one object per line, the time in UTC, the message JSON-escaped
///          (invalid UTF-8 replaced by U+FFFD), so that every line parses as JSON.
void configure_logging(const LogOptions& log);

}  // namespace deform::server
