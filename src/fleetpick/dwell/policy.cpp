#include "fleetpick/dwell/policy.h"
