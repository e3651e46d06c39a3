// A volume expressed in another world frame without resampling: the voxels stay, only
// the placement changes. With voxel (i,j,k) at p = offset + D (i sx, j sy, k sz) in the
// source frame, T p = (R offset + t) + (R D)(i sx, j sy, k sz), so Offset becomes
// T offset and TransformMatrix becomes R D: exact, whatever the rotation.
#pragma once

#include "engine/geometry/rigid3.h"
#include "engine/io/metaimage.h"

namespace skinmap::server {

Volume8 volume_in_frame(Volume8 volume, const Rigid3& target_from_source);

}  // namespace skinmap::server
