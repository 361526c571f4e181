// peendem/peendem.hpp: the umbrella header. Optional back-ends (file formats, FEM export) are
// not included here; include them on purpose.
#pragma once

#include "peendem/core/effective.hpp"
#include "peendem/core/error.hpp"
#include "peendem/core/lanes.hpp"
#include "peendem/core/material.hpp"
#include "peendem/core/particles.hpp"
#include "peendem/core/time_step.hpp"

#include "peendem/contact/contact_law.hpp"
#include "peendem/contact/damping.hpp"
#include "peendem/contact/normal.hpp"
#include "peendem/contact/restitution_map.hpp"
#include "peendem/contact/tangential.hpp"

#include "peendem/integrate/binary_impact.hpp"
