// deformclient._codec: the project's Edit frame decoder (core/io/frame_codec.h) and state
// checksum (core/stream/quantization.h) for Python, so that scripts decode Draco frames into
// the same grid integers as the C++ EditClient. Only decoding and the checksum live here; the
// stream bookkeeping (delta bases, prediction) is deformclient/frames.py, on numpy arrays.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

#include "io/frame_codec.h"
#include "stream/quantization.h"

namespace py = pybind11;

namespace {

// A decode failure (a frame that is not what it claims to be): FrameError in Python.
struct FrameError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Views of the parts' bytes; the caller keeps the bytes objects alive (they stay referenced
// by the argument list for the whole call, GIL released or not).
std::vector<std::string_view> views(const std::vector<py::bytes>& parts) {
  std::vector<std::string_view> out;
  out.reserve(parts.size());
  for (const py::bytes& p : parts) {
    char* data = nullptr;
    Py_ssize_t size = 0;
    if (PyBytes_AsStringAndSize(p.ptr(), &data, &size) != 0) throw py::error_already_set();
    out.emplace_back(data, static_cast<std::size_t>(size));
  }
  return out;
}

// Hands a vector to numpy without copying: the array owns it through a capsule.
py::array_t<std::int32_t> to_array(std::vector<std::int32_t>&& v) {
  auto* owned = new std::vector<std::int32_t>(std::move(v));
  py::capsule free_when_done(owned,
                             [](void* p) { delete static_cast<std::vector<std::int32_t>*>(p); });
  return py::array_t<std::int32_t>({static_cast<py::ssize_t>(owned->size())}, owned->data(),
                                   free_when_done);
}

void check(const deform::Status& s) {
  if (!s.is_ok()) throw FrameError(s.to_string());
}

}  // namespace

PYBIND11_MODULE(_codec, m) {
  m.doc() = "deformd's Edit frame decoder (Draco point clouds of grid integers) and checksum.";
  auto frame_error = py::register_exception<FrameError>(m, "FrameError", PyExc_ValueError);
  frame_error.attr("__doc__") =
      "A frame payload that does not decode as the frame says (the core's DataLoss status).";

  m.def(
      "decode_points",
      [](const std::vector<py::bytes>& parts, int count) {
        const std::vector<std::string_view> v = views(parts);
        std::vector<std::int32_t> out;
        deform::Status s;
        {
          py::gil_scoped_release unlocked;  // Draco decoding needs no Python objects
          s = deform::decode_draco_points_parts(v, count, out, nullptr);
        }
        check(s);
        return to_array(std::move(out));
      },
      py::arg("parts"), py::arg("count"),
      "Decodes a keyframe's or dense delta's Draco parts (or its one payload, as a list of one) "
      "into 3 * count int32, x y z per vertex. Raises FrameError when the bytes do not decode "
      "or hold another number of points.");

  m.def(
      "decode_sparse",
      [](const std::vector<py::bytes>& parts, int vertex_count) {
        const std::vector<std::string_view> v = views(parts);
        std::vector<std::int32_t> ids, xyz;
        deform::Status s;
        {
          py::gil_scoped_release unlocked;
          s = deform::decode_draco_sparse_parts(v, vertex_count, ids, xyz, nullptr);
        }
        check(s);
        return py::make_tuple(to_array(std::move(ids)), to_array(std::move(xyz)));
      },
      py::arg("parts"), py::arg("vertex_count"),
      "Decodes a sparse delta's Draco parts into (ids, values): increasing vertex ids below "
      "vertex_count and 3 int32 differences per id. Raises FrameError on malformed bytes.");

  m.def(
      "state_checksum",
      [](py::array_t<std::int32_t, py::array::c_style | py::array::forcecast> state) {
        return deform::state_checksum(state.data(), static_cast<std::size_t>(state.size()));
      },
      py::arg("state"),
      "The 64-bit checksum of a grid state (int32, x y z per vertex), as Frame.checksum.");

  m.def("draco_version", &deform::draco_version, "The Draco version the decoder links.");
}
