#include "client/viewer/script.h"

#include <cmath>
#include <sstream>

#include "client/client.h"
#include "io/io_detail.h"

namespace deform::view {
namespace {

using Kind = ScriptCommand::Kind;

Result<Role> parse_role(const std::string& word) {
  if (word == "fixed") return Role::Fixed;
  if (word == "handle") return Role::Handle;
  if (word == "free") return Role::Free;
  return invalid_argument("role must be fixed, handle or free, not '" + word + "'");
}

Result<double> parse_number(const std::string& word) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(word, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != word.size() || !std::isfinite(v))
    return invalid_argument("'" + word + "' is not a number");
  return v;
}

// The words of a line after the command word must be exactly `n`.
Status expect_words(const std::vector<std::string>& w, std::size_t n, const char* usage) {
  if (w.size() != n + 1) return invalid_argument(std::string("usage: ") + usage);
  return Status::ok();
}

Status fill_numbers(const std::vector<std::string>& w, std::size_t first, std::size_t count,
                    ScriptCommand& c) {
  for (std::size_t k = 0; k < count; ++k) {
    DEFORM_ASSIGN_OR_RETURN(c.v[k], parse_number(w[first + k]));
  }
  return Status::ok();
}

Status parse_select(const std::vector<std::string>& w, ScriptCommand& c) {
  static const char* usage =
      "select fixed|handle|free box X0 Y0 X1 Y1 | brush X Y RADIUS | ids 1,2,10-20";
  if (w.size() < 3) return invalid_argument(std::string("usage: ") + usage);
  DEFORM_ASSIGN_OR_RETURN(c.role, parse_role(w[1]));
  if (w[2] == "box") {
    c.kind = Kind::SelectBox;
    if (w.size() != 7) return invalid_argument(std::string("usage: ") + usage);
    return fill_numbers(w, 3, 4, c);
  }
  if (w[2] == "brush") {
    c.kind = Kind::SelectBrush;
    if (w.size() != 6) return invalid_argument(std::string("usage: ") + usage);
    DEFORM_RETURN_IF_ERROR(fill_numbers(w, 3, 3, c));
    if (c.v[2] <= 0) return invalid_argument("the brush radius must be positive");
    return Status::ok();
  }
  if (w[2] == "ids") {
    c.kind = Kind::SelectIds;
    if (w.size() != 4) return invalid_argument(std::string("usage: ") + usage);
    DEFORM_ASSIGN_OR_RETURN(const auto ids, client::parse_id_list(w[3]));
    for (const auto id : ids) {
      if (id > static_cast<std::uint32_t>(INT32_MAX)) return invalid_argument("id out of range");
      c.ids.push_back(static_cast<int>(id));
    }
    return Status::ok();
  }
  return invalid_argument(std::string("usage: ") + usage);
}

Status parse_line(const std::vector<std::string>& w, ScriptCommand& c) {
  const std::string& cmd = w[0];
  const auto one_arg = [&](Kind kind, const char* usage) {
    c.kind = kind;
    DEFORM_RETURN_IF_ERROR(expect_words(w, 1, usage));
    c.arg = w[1];
    return Status::ok();
  };
  if (cmd == "load") return one_arg(Kind::Load, "load PATH");
  if (cmd == "connect") return one_arg(Kind::Connect, "connect HOST:PORT");
  if (cmd == "method") return one_arg(Kind::Method, "method NAME");
  if (cmd == "screenshot") return one_arg(Kind::Screenshot, "screenshot PATH.png");
  if (cmd == "screenshot-window") return one_arg(Kind::WindowShot, "screenshot-window PATH.png");
  if (cmd == "save") return one_arg(Kind::Save, "save PATH");
  if (cmd == "stats") return one_arg(Kind::Stats, "stats PATH.json");
  if (cmd == "option") {
    DEFORM_RETURN_IF_ERROR(one_arg(Kind::Option, "option KEY=VALUE"));
    if (c.arg.find('=') == std::string::npos || c.arg.front() == '=')
      return invalid_argument("usage: option KEY=VALUE");
    return Status::ok();
  }
  if (cmd == "select") return parse_select(w, c);
  if (cmd == "clear") {
    c.kind = Kind::Clear;
    DEFORM_RETURN_IF_ERROR(expect_words(w, 1, "clear fixed|handle"));
    DEFORM_ASSIGN_OR_RETURN(c.role, parse_role(w[1]));
    return Status::ok();
  }
  if (cmd == "view") {
    c.kind = Kind::View;
    DEFORM_RETURN_IF_ERROR(expect_words(w, 2, "view YAW PITCH"));
    return fill_numbers(w, 1, 2, c);
  }
  if (cmd == "drag") {
    c.kind = Kind::Drag;
    DEFORM_RETURN_IF_ERROR(expect_words(w, 2, "drag DX DY"));
    return fill_numbers(w, 1, 2, c);
  }
  if (cmd == "rotate") {
    c.kind = Kind::Rotate;
    DEFORM_RETURN_IF_ERROR(expect_words(w, 1, "rotate DEGREES"));
    return fill_numbers(w, 1, 1, c);
  }
  if (cmd == "wait") {
    if (w.size() == 3 && w[1] == "frames") {
      c.kind = Kind::WaitFrames;
      DEFORM_RETURN_IF_ERROR(fill_numbers(w, 2, 1, c));
    } else {
      c.kind = Kind::WaitMs;
      DEFORM_RETURN_IF_ERROR(expect_words(w, 1, "wait MS | wait frames N"));
      DEFORM_RETURN_IF_ERROR(fill_numbers(w, 1, 1, c));
    }
    if (c.v[0] < 0) return invalid_argument("wait needs a non-negative number");
    return Status::ok();
  }
  if (cmd == "quit") {
    c.kind = Kind::Quit;
    return expect_words(w, 0, "quit");
  }
  return invalid_argument("unknown command '" + cmd + "'");
}

}  // namespace

Result<std::vector<ScriptCommand>> parse_script(std::string_view text) {
  std::vector<ScriptCommand> out;
  std::istringstream in{std::string(text)};
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string body = line.substr(0, line.find('#'));
    std::istringstream words(body);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    if (w.empty()) continue;
    ScriptCommand c;
    c.line = number;
    c.text = line;
    if (Status s = parse_line(w, c); !s.is_ok())
      return invalid_argument("script line " + std::to_string(number) + " '" + line +
                              "': " + s.message());
    out.push_back(std::move(c));
  }
  return out;
}

Result<std::vector<ScriptCommand>> load_script(const std::string& path) {
  DEFORM_ASSIGN_OR_RETURN(const std::string text, detail::file_contents(path));
  return parse_script(text);
}

}  // namespace deform::view
