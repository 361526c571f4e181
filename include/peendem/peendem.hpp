// peendem/peendem.hpp: the umbrella header, in the order data flows through a step
// (core; emit -> spatial -> contact + restitution -> integrate). Optional back-ends (file
// formats, FEM export) are not included here; include them on purpose.
#pragma once

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/core/material.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/core/time_step.hpp"

#include "peendem/emit/circular_nozzle.hpp"
#include "peendem/emit/emitter.hpp"
#include "peendem/emit/shot_list.hpp"

#include "peendem/geometry/mesh.hpp"
#include "peendem/geometry/wall_contact.hpp"
#include "peendem/geometry/walls.hpp"

#include "peendem/spatial/cell_list.hpp"
#include "peendem/spatial/no_pairs.hpp"
#include "peendem/spatial/pairs.hpp"

#include "peendem/contact/contact_law.hpp"
#include "peendem/contact/damping.hpp"
#include "peendem/contact/normal.hpp"
#include "peendem/contact/pair_loop.hpp"
#include "peendem/contact/restitution_map.hpp"
#include "peendem/contact/tangential.hpp"

#include "peendem/restitution/fixed.hpp"
#include "peendem/restitution/hardening_curve.hpp"
#include "peendem/restitution/impact_condition_table.hpp"
#include "peendem/restitution/impact_count_table.hpp"
#include "peendem/restitution/impact_info.hpp"
#include "peendem/restitution/spot_counter.hpp"

#include "peendem/integrate/binary_impact.hpp"
