// Draco .drc reading and writing. Draco is used only here (STYLE.md, layering).
//
// Writing uses the sequential mesh encoding, which keeps the point order and the face order
// (the Edgebreaker encoding would renumber vertices, and vertex ids are the service's API).
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/mesh/mesh.h>

#include <cmath>
#include <memory>
#include <string>

#include "common/index.h"
#include "io/io_detail.h"

namespace deform::detail {

Result<Mesh> read_draco(std::string_view bytes, const ReadLimits& limits) {
  const EffectiveLimits lim(limits);
  if (bytes.empty()) return invalid_argument("empty Draco file");
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  {
    auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
    if (!type.ok())
      return invalid_argument(std::string("not a Draco file: ") + type.status().error_msg());
    if (type.value() == draco::POINT_CLOUD)
      return invalid_argument("the Draco file holds a point cloud without faces, not a mesh");
    if (type.value() != draco::TRIANGULAR_MESH)
      return invalid_argument("the Draco file holds no triangle mesh");
  }
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok())
    return invalid_argument(std::string("Draco decoding failed: ") + decoded.status().error_msg());
  const std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
  if (!dm) return invalid_argument("Draco decoding failed: no mesh");
  const std::size_t nv = dm->num_points();
  const std::size_t nf = dm->num_faces();
  if (nv > lim.max_vertices)
    return resource_exhausted(too_many("vertices", nv, lim.max_vertices, "max_vertices"));
  if (nf > lim.max_faces)
    return resource_exhausted(too_many("faces", nf, lim.max_faces, "max_faces"));
  DEFORM_RETURN_IF_ERROR(require_vertices(nv));
  if (nf == 0) return invalid_argument("the Draco mesh has no faces");
  const draco::PointAttribute* pos = dm->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!pos) return invalid_argument("the Draco mesh has no POSITION attribute");
  switch (pos->data_type()) {
    case draco::DT_INT8:
    case draco::DT_UINT8:
    case draco::DT_INT16:
    case draco::DT_UINT16:
    case draco::DT_INT32:
    case draco::DT_UINT32:
    case draco::DT_FLOAT32:
    case draco::DT_FLOAT64: break;
    default:  // bool, 64-bit integers, invalid
      return invalid_argument("the Draco POSITION attribute has unsupported data type " +
                              std::to_string(static_cast<int>(pos->data_type())));
  }
  if (pos->num_components() < 3)
    return invalid_argument("the Draco POSITION attribute has " +
                            std::to_string(static_cast<int>(pos->num_components())) +
                            " components, expected 3");

  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(nv), 3);
  m.F.resize(static_cast<Eigen::Index>(nf), 3);
  for (std::size_t i = 0; i < nv; ++i) {
    const draco::AttributeValueIndex avi =
        pos->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i)));
    if (avi.value() >= pos->size())
      return invalid_argument("Draco point " + std::to_string(i) + " maps to position " +
                              std::to_string(avi.value()) + " of " + std::to_string(pos->size()));
    double xyz[3] = {0, 0, 0};
    if (!pos->ConvertValue<double>(avi, 3, xyz))
      return invalid_argument("Draco point " + std::to_string(i) + ": position not convertible");
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(xyz[k]))
        return invalid_argument("Draco point " + std::to_string(i) +
                                " has a non-finite coordinate");
      m.V(static_cast<Eigen::Index>(i), k) = xyz[k];
    }
  }
  for (std::size_t f = 0; f < nf; ++f) {
    const draco::Mesh::Face& face = dm->face(draco::FaceIndex(static_cast<std::uint32_t>(f)));
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t id = face[k].value();
      if (id >= nv)
        return invalid_argument("Draco face " + std::to_string(f) + " references point " +
                                std::to_string(id) + " but the mesh has " + std::to_string(nv) +
                                " points");
      m.F(static_cast<Eigen::Index>(f), k) = static_cast<int>(id);
    }
  }
  return Mesh(std::move(m));
}

Result<std::string> write_draco(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                const WriteOptions& options) {
  const int bits = options.draco_position_bits;
  if (bits < 0 || bits > 30)
    return invalid_argument("WriteOptions::draco_position_bits is " + std::to_string(bits) +
                            ", expected 0 (no quantization) to 30");
  const std::size_t nv = to_size(V.rows());
  const std::size_t nf = to_size(F.rows());
  draco::Mesh dm;
  dm.set_num_points(static_cast<std::uint32_t>(nv));
  // Without quantization the positions are stored as float64, so that they round-trip
  // exactly; Draco's quantization works on float32 values.
  const bool exact = bits == 0;
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3,
          exact ? draco::DT_FLOAT64 : draco::DT_FLOAT32, false,
          exact ? sizeof(double) * 3 : sizeof(float) * 3, 0);
  const int att_id = dm.AddAttribute(ga, true, static_cast<std::uint32_t>(nv));
  if (att_id < 0) return internal_error("Draco: cannot add the POSITION attribute");
  draco::PointAttribute* pa = dm.attribute(att_id);
  for (std::size_t i = 0; i < nv; ++i) {
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    const draco::AttributeValueIndex avi(static_cast<std::uint32_t>(i));
    if (exact) {
      const double xyz[3] = {V(r, 0), V(r, 1), V(r, 2)};
      pa->SetAttributeValue(avi, xyz);
    } else {
      const float xyz[3] = {static_cast<float>(V(r, 0)), static_cast<float>(V(r, 1)),
                            static_cast<float>(V(r, 2))};
      pa->SetAttributeValue(avi, xyz);
    }
  }
  dm.SetNumFaces(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Eigen::Index r = static_cast<Eigen::Index>(f);
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(static_cast<std::uint32_t>(F(r, k)));
    dm.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)), face);
  }
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  if (bits > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
  draco::EncoderBuffer out;
  const draco::Status s = encoder.EncodeMeshToBuffer(dm, &out);
  if (!s.ok()) return internal_error(std::string("Draco encoding failed: ") + s.error_msg());
  return std::string(out.data(), out.size());
}

}  // namespace deform::detail
