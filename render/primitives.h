// Procedural meshes for the built-in scenes and tests.
//
// Boxes, spheres and tori are closed: every edge is shared by two faces once
// vertices with equal positions are identified (boxes and the sphere seam
// duplicate positions to carry flat or wrapped normals; topology code welds
// by position). The plane is open (one-sided ground). Winding is
// counter-clockwise seen from outside. Thread safety: pure functions.
#pragma once

#include <string>

#include "render/mesh.h"

namespace wallsync::render {

Mesh make_box(const std::string& name, glm::vec3 size);
Mesh make_sphere(const std::string& name, float radius, int slices, int stacks);
Mesh make_torus(const std::string& name, float major_radius, float minor_radius, int major_segments,
                int minor_segments);
// A square in the y = 0 plane facing +y, `size` metres across, centred at the origin.
Mesh make_plane(const std::string& name, float size);
// A rectangle in the z = 0 plane facing +z, width along x, height along y.
Mesh make_quad(const std::string& name, float width, float height);

}  // namespace wallsync::render
