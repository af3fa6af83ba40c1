// Scripted sessions (`deform-view --script FILE`): one UI action per line, run in order by the
// viewer as if a person did them. The format is described in client/viewer/README.md; '#'
// starts a comment, blank lines are skipped. Parsing is separate from running so that a bad
// script fails before anything is sent.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "client/viewer/editor_model.h"
#include "common/status.h"

namespace deform::view {

struct ScriptCommand {
  enum class Kind {
    Load,         ///< load PATH (a mesh file or a scenario .json)
    Connect,      ///< connect ADDR
    Method,       ///< method NAME
    Option,       ///< option KEY=VALUE (a method option; before the method's session starts)
    View,         ///< view YAW PITCH (degrees; re-fits the camera)
    SelectBox,    ///< select fixed|handle|free box X0 Y0 X1 Y1 (pixels)
    SelectBrush,  ///< select fixed|handle|free brush X Y RADIUS (pixels)
    SelectIds,    ///< select fixed|handle|free ids 1,2,10-20
    Clear,        ///< clear fixed|handle
    Drag,         ///< drag DX DY (pixels, the handles' centroid in the view plane)
    Rotate,       ///< rotate DEG (about the view axis through the handles' centroid)
    WaitMs,       ///< wait MS
    WaitFrames,   ///< wait frames N (N more frames from the server, at most 30 s)
    Screenshot,   ///< screenshot PATH (.png; the 3-D view without the panels)
    WindowShot,   ///< screenshot-window PATH (.png; the whole window, panels included)
    Save,         ///< save PATH (.obj, .ply, .drc, ...: the current positions)
    Stats,        ///< stats PATH (.json: the overlay's figures, StreamStats)
    Quit,         ///< quit (the end of the script quits too)
  };
  Kind kind = Kind::Quit;
  int line = 0;                ///< 1-based line in the script
  std::string text;            ///< the line as written, for messages
  std::string arg;             ///< Load/Connect/Method/Option/Screenshot/Save: the argument
  Role role = Role::Free;      ///< Select*, Clear
  double v[4] = {0, 0, 0, 0};  ///< numbers: box corners, brush x y r, drag dx dy, degrees, ms, n
  std::vector<int> ids;        ///< SelectIds
};

/// Parses a whole script. Errors: InvalidArgument naming the line and what is wrong.
Result<std::vector<ScriptCommand>> parse_script(std::string_view text);
/// Reads and parses a script file. Errors: NotFound, and those of parse_script.
Result<std::vector<ScriptCommand>> load_script(const std::string& path);

}  // namespace deform::view
