// SPDX-License-Identifier: Apache-2.0
#include "core/io/obj.h"

#include <fstream>

#include "core/base/atomic_file.h"

namespace mvhsi::io {

Status writeObj(const std::filesystem::path& path, const PlyData& d) {
  if (Status s = validatePly(d); !s.ok()) return annotate(s, path.string());
  Status s = writeFileAtomicWith(path, [&](const std::filesystem::path& tmp) -> Status {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return absl::PermissionDeniedError(fmt::format("cannot open {} for writing", tmp.string()));
    std::string buf;
    auto flush = [&] {
      out << buf;
      buf.clear();
    };
    buf += "# mvhsi mesh (lengths in mm)\n";
    for (size_t i = 0; i < d.positions.size(); ++i) {
      const auto& p = d.positions[i];
      if (d.colors.empty()) {
        buf += fmt::format("v {} {} {}\n", p[0], p[1], p[2]);
      } else {
        const auto& c = d.colors[i];
        buf += fmt::format("v {} {} {} {:.4f} {:.4f} {:.4f}\n", p[0], p[1], p[2], c[2] / 255.0, c[1] / 255.0,
                           c[0] / 255.0);
      }
      if (buf.size() > (1u << 22)) flush();
    }
    for (const auto& n : d.normals) {
      buf += fmt::format("vn {} {} {}\n", n[0], n[1], n[2]);
      if (buf.size() > (1u << 22)) flush();
    }
    const bool has_n = !d.normals.empty();
    for (const auto& f : d.faces) {
      if (has_n)
        buf += fmt::format("f {0}//{0} {1}//{1} {2}//{2}\n", f[0] + 1, f[1] + 1, f[2] + 1);
      else
        buf += fmt::format("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
      if (buf.size() > (1u << 22)) flush();
    }
    flush();
    out.close();
    return out.good() ? OkStatus() : absl::ResourceExhaustedError("write failed (disk full?)");
  });
  return annotate(s, path.string());
}

}  // namespace mvhsi::io
