// Marker pairs as text: the `.cons` format of Sumner & Popović's deformation transfer data
// (../shared/meshes/transfer/horse_camel.cons): the first line is the number of pairs, then one
// pair of 0-based vertex ids per line, separated by a comma and/or whitespace ("750, 3386").
// Which mesh each column indexes is the file's convention, not the format's: the readers return
// the pairs in file order (first column, second column) and leave the meaning to the caller.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/status.h"

namespace deform {

/// Parses `.cons` text. Blank lines and lines starting with '#' are skipped.
/// Errors: InvalidArgument naming the line for a missing or bad count, a line that is not two
/// non-negative integers below 2^31, fewer or more pairs than the count.
Result<std::vector<std::pair<int, int>>> parse_marker_pairs(std::string_view text);

/// Reads and parses a `.cons` file. Errors: NotFound when it cannot be opened; those of
/// parse_marker_pairs, prefixed with the path.
Result<std::vector<std::pair<int, int>>> read_marker_pairs_file(const std::string& path);

}  // namespace deform
