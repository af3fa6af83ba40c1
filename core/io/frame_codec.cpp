#include "io/frame_codec.h"

#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/core/draco_version.h>
#include <draco/point_cloud/point_cloud.h>

#include <cstring>
#include <new>

#include "common/index.h"
#include "linalg/worker_pool.h"

namespace deform {
namespace {

int add_int_attribute(draco::PointCloud& pc, draco::GeometryAttribute::Type type, int components,
                      const std::int32_t* data, int count) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(components), draco::DT_INT32, false,
          sizeof(std::int32_t) * components, 0);
  const int id = pc.AddAttribute(ga, /*identity_mapping=*/true, static_cast<std::uint32_t>(count));
  if (count > 0) {
    pc.attribute(id)->buffer()->Write(0, data, sizeof(std::int32_t) * components * count);
  }
  return id;
}

Result<std::string> encode(draco::PointCloud& pc, const std::vector<std::pair<int, bool>>& attrs,
                           int speed) {
  draco::ExpertEncoder encoder(pc);
  encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
  encoder.SetSpeedOptions(speed, speed);
  for (const auto& [id, diff] : attrs) {
    const draco::Status s = encoder.SetAttributePredictionScheme(
        id, diff ? draco::PREDICTION_DIFFERENCE : draco::PREDICTION_NONE);
    if (!s.ok()) return internal_error(std::string("draco: ") + s.error_msg());
  }
  draco::EncoderBuffer buffer;
  const draco::Status s = encoder.EncodeToBuffer(&buffer);
  if (!s.ok()) return internal_error(std::string("draco encode failed: ") + s.error_msg());
  return std::string(buffer.data(), buffer.size());
}

Result<std::unique_ptr<draco::PointCloud>> decode(std::string_view bytes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto r = decoder.DecodePointCloudFromBuffer(&buffer);
  if (!r.ok())
    return data_loss(std::string("draco frame does not decode: ") + r.status().error_msg());
  return std::move(r).value();
}

Status copy_int_attribute(const draco::PointAttribute* att, int components, int count,
                          const char* what, std::vector<std::int32_t>& out) {
  if (att == nullptr) return data_loss(std::string("draco frame has no ") + what + " attribute");
  if (att->data_type() != draco::DT_INT32 || att->num_components() != components) {
    return data_loss(std::string("draco frame ") + what + " attribute is not int32 x " +
                     std::to_string(components));
  }
  out.resize(static_cast<std::size_t>(components) * static_cast<std::size_t>(count));
  if (count == 0) return Status::ok();
  // What our encoder makes: one int32 value per point, in point order, packed: copy it whole.
  if (att->is_mapping_identity() && att->size() == static_cast<std::size_t>(count) &&
      att->byte_stride() == static_cast<std::int64_t>(sizeof(std::int32_t)) * components &&
      att->byte_offset() == 0) {
    std::memcpy(out.data(), att->GetAddress(draco::AttributeValueIndex(0)),
                sizeof(std::int32_t) * out.size());
    return Status::ok();
  }
  for (int i = 0; i < count; ++i) {
    const draco::AttributeValueIndex v =
        att->mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i)));
    if (!att->ConvertValue<std::int32_t>(v, static_cast<std::int8_t>(components),
                                         out.data() + static_cast<std::size_t>(components) * i)) {
      return data_loss(std::string("draco frame ") + what + " value " + std::to_string(i) +
                       " is unreadable");
    }
  }
  return Status::ok();
}

}  // namespace

Result<std::string> encode_draco_points(const std::int32_t* xyz, int count,
                                        const DracoFrameOptions& options) {
  draco::PointCloud pc;
  pc.set_num_points(static_cast<std::uint32_t>(count));
  const int id = add_int_attribute(pc, draco::GeometryAttribute::POSITION, 3, xyz, count);
  return encode(pc, {{id, options.predict_difference}}, options.speed);
}

Status decode_draco_points(std::string_view bytes, int expected_count,
                           std::vector<std::int32_t>& out) {
  DEFORM_ASSIGN_OR_RETURN(auto pc, decode(bytes));
  const int n = static_cast<int>(pc->num_points());
  if (expected_count >= 0 && n != expected_count) {
    return data_loss("draco frame has " + std::to_string(n) + " points, expected " +
                     std::to_string(expected_count));
  }
  return copy_int_attribute(pc->GetNamedAttribute(draco::GeometryAttribute::POSITION), 3, n,
                            "position", out);
}

namespace {

// encode_draco_sparse() of the n entries at ids / xyz (3 per id).
Result<std::string> encode_sparse_range(const std::int32_t* ids, const std::int32_t* xyz, int n,
                                        const DracoFrameOptions& options) {
  std::vector<std::int32_t> gaps(to_size(n));
  for (int i = 0; i < n; ++i) gaps[i] = ids[i] - (i ? ids[i - 1] : 0);
  draco::PointCloud pc;
  pc.set_num_points(static_cast<std::uint32_t>(n));
  const int gid = add_int_attribute(pc, draco::GeometryAttribute::GENERIC, 1, gaps.data(), n);
  const int pid = add_int_attribute(pc, draco::GeometryAttribute::POSITION, 3, xyz, n);
  return encode(pc, {{gid, false}, {pid, options.predict_difference}}, options.speed);
}

}  // namespace

Result<std::string> encode_draco_sparse(const std::vector<std::int32_t>& ids,
                                        const std::vector<std::int32_t>& xyz,
                                        const DracoFrameOptions& options) {
  if (xyz.size() != 3 * ids.size()) return internal_error("sparse frame: 3 values per id expected");
  return encode_sparse_range(ids.data(), xyz.data(), static_cast<int>(ids.size()), options);
}

Status decode_draco_sparse(std::string_view bytes, int vertex_count, std::vector<std::int32_t>& ids,
                           std::vector<std::int32_t>& xyz) {
  DEFORM_ASSIGN_OR_RETURN(auto pc, decode(bytes));
  const int n = static_cast<int>(pc->num_points());
  if (n > vertex_count) return data_loss("sparse frame has more points than the mesh has vertices");
  DEFORM_RETURN_IF_ERROR(copy_int_attribute(
      pc->GetNamedAttribute(draco::GeometryAttribute::GENERIC), 1, n, "id", ids));
  DEFORM_RETURN_IF_ERROR(copy_int_attribute(
      pc->GetNamedAttribute(draco::GeometryAttribute::POSITION), 3, n, "position", xyz));
  std::int64_t id = 0;
  for (int i = 0; i < n; ++i) {
    const std::int32_t gap = ids[i];
    if (gap < (i ? 1 : 0))
      return data_loss("sparse frame ids are not increasing at entry " + std::to_string(i));
    id += gap;
    if (id >= vertex_count)
      return data_loss("sparse frame id " + std::to_string(id) + " is out of range");
    ids[i] = static_cast<std::int32_t>(id);
  }
  return Status::ok();
}

namespace {

std::size_t range_begin(int k, int count, int parts) {
  return static_cast<std::size_t>(static_cast<std::int64_t>(k) * count / parts);
}

// Runs fn(k) for k in [0, parts) on the pool (or serially) and returns the first error.
template <class Fn>
Status run_parts(int parts, WorkerPool* pool, Fn&& fn) {
  std::vector<Status> status(to_size(parts));
  auto task = [&](int k) {
    try {
      status[k] = fn(k);
    } catch (const std::bad_alloc&) {
      status[k] = resource_exhausted("out of memory in the frame codec");
    }
  };
  if (pool && parts > 1) {
    pool->run(parts, task);
  } else {
    for (int k = 0; k < parts; ++k) task(k);
  }
  for (Status& s : status)
    if (!s.is_ok()) return s;
  return Status::ok();
}

}  // namespace

Result<std::vector<std::string>> encode_draco_points_parts(const std::int32_t* xyz, int count,
                                                           int parts,
                                                           const DracoFrameOptions& options,
                                                           WorkerPool* pool) {
  if (parts < 1) return internal_error("frame parts must be >= 1");
  std::vector<std::string> out(to_size(parts));
  DEFORM_RETURN_IF_ERROR(run_parts(parts, pool, [&](int k) -> Status {
    const std::size_t b = range_begin(k, count, parts), e = range_begin(k + 1, count, parts);
    DEFORM_ASSIGN_OR_RETURN(out[k],
                            encode_draco_points(xyz + 3 * b, static_cast<int>(e - b), options));
    return Status::ok();
  }));
  return out;
}

Status decode_draco_points_parts(const std::vector<std::string_view>& parts, int expected_count,
                                 std::vector<std::int32_t>& out, WorkerPool* pool) {
  if (parts.size() == 1) return decode_draco_points(parts[0], expected_count, out);
  const int np = static_cast<int>(parts.size());
  std::vector<std::vector<std::int32_t>> decoded(parts.size());
  DEFORM_RETURN_IF_ERROR(run_parts(np, pool, [&](int k) -> Status {
    const Status s = decode_draco_points(parts[k], -1, decoded[k]);
    return s.is_ok() ? s : s.with_context("frame part " + std::to_string(k));
  }));
  std::size_t total = 0;
  for (const auto& d : decoded) total += d.size();
  if (expected_count >= 0 && total != 3 * static_cast<std::size_t>(expected_count)) {
    return data_loss("draco frame parts hold " + std::to_string(total / 3) + " points, expected " +
                     std::to_string(expected_count));
  }
  out.resize(total);
  std::size_t at = 0;
  for (const auto& d : decoded) {
    std::copy(d.begin(), d.end(), out.begin() + static_cast<std::ptrdiff_t>(at));
    at += d.size();
  }
  return Status::ok();
}

Result<std::vector<std::string>> encode_draco_sparse_parts(const std::vector<std::int32_t>& ids,
                                                           const std::vector<std::int32_t>& xyz,
                                                           int parts,
                                                           const DracoFrameOptions& options,
                                                           WorkerPool* pool) {
  if (parts < 1) return internal_error("frame parts must be >= 1");
  if (xyz.size() != 3 * ids.size()) return internal_error("sparse frame: 3 values per id expected");
  const int count = static_cast<int>(ids.size());
  std::vector<std::string> out(to_size(parts));
  DEFORM_RETURN_IF_ERROR(run_parts(parts, pool, [&](int k) -> Status {
    const std::size_t b = range_begin(k, count, parts), e = range_begin(k + 1, count, parts);
    DEFORM_ASSIGN_OR_RETURN(out[k], encode_sparse_range(ids.data() + b, xyz.data() + 3 * b,
                                                        static_cast<int>(e - b), options));
    return Status::ok();
  }));
  return out;
}

Status decode_draco_sparse_parts(const std::vector<std::string_view>& parts, int vertex_count,
                                 std::vector<std::int32_t>& ids, std::vector<std::int32_t>& xyz,
                                 WorkerPool* pool) {
  if (parts.size() == 1) return decode_draco_sparse(parts[0], vertex_count, ids, xyz);
  const int np = static_cast<int>(parts.size());
  std::vector<std::vector<std::int32_t>> pid(parts.size()), pxyz(parts.size());
  DEFORM_RETURN_IF_ERROR(run_parts(np, pool, [&](int k) -> Status {
    const std::size_t u = to_size(k);
    const Status s = decode_draco_sparse(parts[u], vertex_count, pid[u], pxyz[u]);
    return s.is_ok() ? s : s.with_context("frame part " + std::to_string(k));
  }));
  ids.clear();
  xyz.clear();
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (!pid[k].empty() && !ids.empty() && pid[k].front() <= ids.back())
      return data_loss("sparse frame ids are not increasing at part " + std::to_string(k));
    ids.insert(ids.end(), pid[k].begin(), pid[k].end());
    xyz.insert(xyz.end(), pxyz[k].begin(), pxyz[k].end());
  }
  return Status::ok();
}

const char* draco_version() {
  return draco::kDracoVersion;
}

}  // namespace deform
