#include "fleetpick/geometry/geometry.h"
