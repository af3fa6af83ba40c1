#include "deform/method_options.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace deform {
namespace {

std::string list(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t k = 0; k < names.size(); ++k) s += (k ? ", " : "") + names[k];
  return s;
}

std::string format(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

}  // namespace

Result<OptionReader> OptionReader::create(const MethodSpec& spec, const MethodOptions& options) {
  for (const auto& [key, value] : options) {
    bool known = false;
    for (const OptionSpec& o : spec.options) known = known || o.name == key;
    if (!known) {
      std::vector<std::string> names;
      for (const OptionSpec& o : spec.options) names.push_back(o.name);
      return invalid_argument("method '" + spec.name + "' has no option '" + key + "' (valid: " +
                              (names.empty() ? std::string("none") : list(names)) + ")");
    }
  }
  return OptionReader(spec, options);
}

Result<const OptionSpec*> OptionReader::find(const std::string& name) const {
  for (const OptionSpec& o : spec_->options)
    if (o.name == name) return &o;
  return internal_error("method '" + spec_->name + "' reads an undeclared option '" + name + "'");
}

std::string OptionReader::raw(const OptionSpec& o) const {
  const auto it = options_->find(o.name);
  return it == options_->end() ? o.default_value : it->second;
}

Result<int> OptionReader::get_int(const std::string& name, int min, int max) const {
  DEFORM_ASSIGN_OR_RETURN(const OptionSpec* o, find(name));
  const std::string s = raw(*o);
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno == ERANGE || v < -2147483647L - 1 || v > 2147483647L) {
    return invalid_argument("option '" + name + "': '" + s + "' is not an integer");
  }
  if (v < min || v > max) {
    return invalid_argument("option '" + name + "': " + s + " is out of range [" +
                            std::to_string(min) + ", " + std::to_string(max) + "]");
  }
  return static_cast<int>(v);
}

Result<double> OptionReader::get_double(const std::string& name, double min, bool min_exclusive,
                                        double max) const {
  DEFORM_ASSIGN_OR_RETURN(const OptionSpec* o, find(name));
  const std::string s = raw(*o);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    return invalid_argument("option '" + name + "': '" + s + "' is not a finite number");
  }
  if ((min_exclusive ? !(v > min) : !(v >= min)) || !(v <= max)) {
    return invalid_argument("option '" + name + "': " + s + " is out of range " +
                            (min_exclusive ? "(" : "[") + format(min) + ", " + format(max) + "]");
  }
  return v;
}

Result<bool> OptionReader::get_bool(const std::string& name) const {
  DEFORM_ASSIGN_OR_RETURN(const OptionSpec* o, find(name));
  const std::string s = raw(*o);
  if (s == "true" || s == "1") return true;
  if (s == "false" || s == "0") return false;
  return invalid_argument("option '" + name + "': '" + s +
                          "' is not a boolean (true, false, 1, 0)");
}

Result<int> OptionReader::get_enum(const std::string& name) const {
  DEFORM_ASSIGN_OR_RETURN(const OptionSpec* o, find(name));
  const std::string s = raw(*o);
  for (std::size_t k = 0; k < o->choices.size(); ++k)
    if (o->choices[k] == s) return static_cast<int>(k);
  return invalid_argument("option '" + name + "': '" + s + "' is not one of " + list(o->choices));
}

// ---------------------------------------------------------------------------------------------

OptionSpec solver_option() {
  return {"solver",
          "enum",
          "auto",
          {"auto", "supernodal", "cholmod", "eigen"},
          "sparse Cholesky backend of the linear system: supernodal (CHOLMOD analysis, own numeric "
          "factorization), cholmod (CHOLMOD supernodal as is) or eigen (SimplicialLDLT); auto = "
          "supernodal (core/linalg/sparse_cholesky.h)"};
}

OptionSpec threads_option() {
  return {"threads",
          "int",
          "0",
          {},
          "threads of the precompute and of each factorization, 0 to 256; 0 = all hardware "
          "threads, 1 = the calling thread only (solves take theirs from the solve request)"};
}

OptionSpec ordering_option() {
  return {
      "ordering",
      "enum",
      "auto",
      {"auto", "amd", "metis"},
      "fill-reducing ordering of the factorization: auto = amd; metis has a third less fill but "
      "costs 3-5x longer to compute (not with solver=eigen)"};
}

// The Laplacian's weights of the methods built on one (laplacian, lse); `note` ends the text.
OptionSpec weights_option(const std::string& note) {
  return {"weights",
          "enum",
          "cotan",
          {"cotan", "uniform"},
          "Laplacian: cotangent weights, or the uniform umbrella operator (x_i minus the mean of "
          "its neighbours)" +
              note};
}

// Every vertex-handle method's treatment of components without a constrained vertex.
OptionSpec free_components_option() {
  return {"free_components",
          "enum",
          "follow",
          {"follow", "rest", "refuse"},
          "a connected component with no constrained vertex: follow = moves rigidly with the "
          "nearest constrained surface (best-fit motion of its 32 nearest vertices there); rest = "
          "stays at rest; refuse = the groups are refused (FAILED_PRECONDITION naming the "
          "pieces) (core/deform/free_components.h)"};
}

Result<CholeskyOptions> read_solver(const OptionReader& r) {
  CholeskyOptions o;
  DEFORM_ASSIGN_OR_RETURN(const int backend, r.get_enum("solver"));
  DEFORM_ASSIGN_OR_RETURN(const int ordering, r.get_enum("ordering"));
  o.backend = static_cast<CholeskyBackend>(backend);  // choices listed in enum order
  o.ordering = static_cast<CholeskyOrdering>(ordering);
  DEFORM_ASSIGN_OR_RETURN(o.threads, r.get_int("threads", 0, 256));
  if (o.backend == CholeskyBackend::Eigen && o.ordering == CholeskyOrdering::Metis) {
    return invalid_argument(
        "option 'ordering': 'metis' needs solver=supernodal or cholmod (eigen orders with amd)");
  }
  return o;
}

}  // namespace deform
