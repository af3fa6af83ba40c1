// deformctl's shape-to-shape subcommands over one session each (client/shape_commands.cpp):
//   transfer     a source's poses carried onto a target (method transfer): one session on the
//                target, each pose streamed as the drive, one file per pose;
//   interpolate  the ARAP interpolation between two poses of a mesh (method interpolate): one
//                session on the first pose, t streamed as the drive, one file per step;
// and the marker files (`--markers`) of create, shape and transfer.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <utility>
#include <vector>

#include "client/client.h"
#include "common/status.h"

namespace deform::client {

/// The pairs of a `.cons` marker file (io/marker_pairs.h) in the wire's order for `method`
/// (v1::MarkerPair: session vertex, input vertex). The file lists each pair as
/// `source vertex, target vertex` in the method's own words, as the paper's horse_camel.cons
/// lists `horse, camel`:
///   transfer  the source is the input source_rest, the target the session's mesh: the columns
///             are swapped;
///   register  the source is the session's mesh, the target the input target: kept.
/// Errors: InvalidArgument for a method that takes no markers; those of
/// read_marker_pairs_file.
Result<std::vector<std::pair<int, int>>> markers_for_method(const std::string& method,
                                                            const std::string& path);

/// Appends the pairs of `path` (markers_for_method) to `out`; nothing for an empty path.
Status add_markers(const std::string& method, const std::string& path,
                   google::protobuf::RepeatedPtrField<v1::MarkerPair>* out);

/// The help text of a `--markers FILE` flag.
extern const char* const kMarkersHelp;

struct TransferCommand {
  CLI::App* app = nullptr;
  std::string source_ref, target_ref, markers, prefix = "transfer";
  std::vector<std::string> poses;
  double quantization = 0;
  bool keep = false;
};

struct InterpolateCommand {
  CLI::App* app = nullptr;
  std::string mesh_a, mesh_b, prefix = "interpolate", extension = "obj";
  int steps = 0;
  double quantization = 0;
  bool keep = false;
};

/// The subcommands' flags, bound by add_shape_commands; must outlive the parse.
struct ShapeCommands {
  TransferCommand transfer;
  InterpolateCommand interpolate;
};

/// Registers `transfer` and `interpolate` on `app`, their flags bound to `out`.
void add_shape_commands(CLI::App& app, ShapeCommands& out);

/// Runs whichever of them was parsed: true when one was, its exit code in `*rc`.
bool run_shape_commands(const ShapeCommands& commands, const ConnectOptions& connect, int* rc);

}  // namespace deform::client
