// trg: umbrella header of the core library.
#pragma once

#include "trg/builder.hpp"
#include "trg/graph.hpp"
#include "trg/params.hpp"
#include "trg/path.hpp"
#include "trg/planner.hpp"
#include "trg/risk.hpp"
#include "trg/standing.hpp"
#include "trg/terrain.hpp"
