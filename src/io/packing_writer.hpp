#pragma once
// Writing a Packing: a CSV that read_packing reads back (header "id,x,y,z[,r][,fixed]", the
// values as stored — metres once units have been applied), and a .vtp for ParaView.
#include <filesystem>
#include <vector>

#include "io/vtk.hpp"
#include "model/packing.hpp"

namespace packrelax {

// `r` when the packing has measured radii; `fixed` (0/1) when mobility has been selected.
void write_packing_csv(const std::filesystem::path& path, const Packing& packing);

// Point data: `id`, `radius` (measured radii, else nominal_diameter/2 when set), `fixed` (when
// selected), plus `extra` fields.
void write_packing_vtp(const std::filesystem::path& path, const Packing& packing,
                       const std::vector<VtkField>& extra = {});

}  // namespace packrelax
