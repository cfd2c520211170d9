#pragma once
// Subcostal fans (beyond the paper): where a leg of the soft-tissue sweep ends at the rib boundary,
// the probe stops and rocks about its array axis t, tilting the beam toward the head and back, as
// a sonographer fans under the costal margin. The soft-tissue sweep's image sheets are upright, so
// its last sheet before the boundary images nothing beyond it; the under-rib sweep's sheet is tilted
// 30 degrees, so at 6 cm depth it lies 35 mm past the boundary. A lesion straddling the boundary at
// depth falls between the two (docs/rib-sweeps.md); the fan sweeps the wedge in between.
//
// The fan keeps the face where it is (the pivot waypoint's position, the probe rotated about t
// through the face centre), so the face stays caudal of the boundary. Only time is added: the
// waypoints after a fan are shifted by its duration.
#include <vector>

#include "plan/serpentine.h"

namespace robus::plan {

class RibRegion;

struct SubcostalFanOptions {
  // The deepest tilt of the beam from the surface normal toward the rib region (rad; its sign is
  // chosen per fan, toward the region). 0 = no fans (the paper's soft-tissue sweep). The default
  // is the paper's under-rib tilt, so the fan meets the under-rib sweep's sheet.
  double tilt_rad = 0.0;
  double angular_speed_rad_per_s = 10.0 * M_PI / 180.0;  // slow enough for the force loop and frame rate
  double step_rad = 1.0 * M_PI / 180.0;                   // waypoint spacing in angle
  // A lateral leg end gets a fan when its probe face (+-face_half_length_m along t) comes this
  // close to the rib region, i.e. where the leg was cut by the boundary (not at the mesh border).
  double trigger_distance_m = 0.008;
  double face_half_length_m = 0.0225;
  // The depth at which "toward the region" is judged: a point of the tilted beam this deep.
  double probe_depth_m = 0.05;
};

struct SubcostalFan {
  std::size_t pivot = 0;       // index of the pivot waypoint in the returned path
  int leg = 0;                 // the lateral leg it ends
  double tilt_rad = 0.0;       // signed tilt reached (rotation about t)
  double face_distance_m = 0.0;  // the face's distance to the rib region at the pivot
  double duration_s = 0.0;
};

struct SubcostalFanResult {
  TransducerPath path;              // the input path with the fans inserted
  std::vector<SubcostalFan> fans;
  double added_s = 0.0;             // total time added
};

// Inserts a fan (0 -> tilt -> 0 about each pivot's t) at every lateral leg end of `path` within
// trigger_distance_m of `region`; `legs` says which legs are lateral (path.leg_waypoints indexes
// them). Waypoint times stay strictly increasing; length_m is unchanged, duration_s grows.
// Throws std::invalid_argument for a non-positive angular speed or step.
SubcostalFanResult add_subcostal_fans(const TransducerPath& path, const std::vector<Leg>& legs, const RibRegion& region,
                                      const SubcostalFanOptions& options);

}  // namespace robus::plan
