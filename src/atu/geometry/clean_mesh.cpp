#include "atu/geometry/clean_mesh.h"

#include "atu/geometry/orient_faces.h"
#include "atu/geometry/remove_degenerate_faces.h"
#include "atu/geometry/weld_vertices.h"

namespace atu::geometry {

TriangleMesh clean_mesh(const TriangleMesh& raw, const CleanOptions& options, CleanReport* report) {
  CleanReport local;
  local.input_vertices = raw.num_vertices();
  local.input_faces = raw.num_faces();
  const float diagonal = raw.vertices.rows() > 0 ? bounding_box(raw.vertices).diagonal().norm() : 0.0f;

  WeldResult welded;
  if (options.weld) {
    welded = weld_vertices(raw, options.weld_tolerance * diagonal);
  } else {
    welded.mesh = raw;
  }
  local.welded_vertices = welded.merged;

  // Zero area relative to the mesh: a face below (1e-7 diagonal)^2 cannot be seen or fitted.
  const float min_area = 0.5f * (1e-7f * diagonal) * (1e-7f * diagonal);
  DegenerateFaceReport degenerate;
  welded.mesh.faces = remove_degenerate_faces(welded.mesh.vertices, welded.mesh.faces, min_area, &degenerate);
  local.repeated_index_faces = degenerate.repeated_index;
  local.zero_area_faces = degenerate.zero_area;
  local.duplicate_faces = degenerate.duplicate;

  TriangleMesh mesh = remove_unreferenced_vertices(welded.mesh);
  local.unreferenced_vertices = welded.mesh.num_vertices() - mesh.num_vertices();

  if (options.orient) {
    const OrientReport orient = orient_faces(mesh.vertices, mesh.faces);
    local.flipped_faces = orient.flipped_for_consistency + orient.flipped_outward;
  }
  if (report) *report = local;
  return mesh;
}

}  // namespace atu::geometry
