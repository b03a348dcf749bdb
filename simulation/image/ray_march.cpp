// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/image/ray_march.h"

namespace trephine {

glm::dvec3 topOfHead(const Image& ct, double boneHu) {
    const ImageGeometry& g = ct.geometry();
    const glm::ivec3 d = g.dims;
    glm::dvec3 p = g.centre();
    double best = -1e300;
    for (int k = 0; k < d.z; ++k)
        if (ct.at(d.x / 2, d.y / 2, k) >= boneHu) {
            const glm::dvec3 q = g.indexToPatient(glm::dvec3(d.x / 2, d.y / 2, k));
            if (q.z > best) best = q.z, p = q;
        }
    return p;
}

} // namespace trephine
