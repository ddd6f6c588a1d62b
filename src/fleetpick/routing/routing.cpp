#include "fleetpick/routing/routing.h"
