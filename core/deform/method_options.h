// Parsing a method's key=value options against its OptionSpec list (methods.h): unknown keys,
// unparsable values and values out of range are InvalidArgument errors that name the key (and
// the value, and what would have been valid).
#pragma once

#include <string>
#include <vector>

#include "common/status.h"
#include "deform/deformer.h"
#include "deform/methods.h"
#include "linalg/sparse_cholesky.h"

namespace deform {

class OptionReader {
 public:
  /// Errors: InvalidArgument naming the first key that `spec` does not list, with the valid keys.
  static Result<OptionReader> create(const MethodSpec& spec, const MethodOptions& options);

  /// The value of option `name` (the given one, or the spec's default), parsed.
  /// Errors: InvalidArgument "option 'iterations': '1x' is not an integer" and the like, or a
  /// range violation ("must be >= 1").
  Result<int> get_int(const std::string& name, int min, int max) const;
  Result<double> get_double(const std::string& name, double min, bool min_exclusive,
                            double max) const;
  Result<bool> get_bool(const std::string& name) const;
  /// Index of the value among the spec's choices.
  Result<int> get_enum(const std::string& name) const;

 private:
  OptionReader(const MethodSpec& spec, const MethodOptions& options)
      : spec_(&spec), options_(&options) {}
  Result<const OptionSpec*> find(const std::string& name) const;
  std::string raw(const OptionSpec& o) const;

  const MethodSpec* spec_;
  const MethodOptions* options_;
};

// Options shared by several methods, one definition each.

/// "solver": the sparse Cholesky backend (read_solver).
OptionSpec solver_option();
/// "ordering": the fill-reducing ordering (read_solver).
OptionSpec ordering_option();
/// "threads" of the precompute and of each factorization (read_solver).
OptionSpec threads_option();
/// "weights": cotan or uniform Laplacian; `note` ends the description.
OptionSpec weights_option(const std::string& note);
/// "free_components": follow, rest or refuse (added by the registry to every method whose spec
/// sets free_components).
OptionSpec free_components_option();
/// The CholeskyOptions of the solver, ordering and threads options. Errors: InvalidArgument for
/// ordering=metis with solver=eigen.
Result<CholeskyOptions> read_solver(const OptionReader& r);

}  // namespace deform
