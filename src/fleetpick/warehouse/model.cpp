#include "fleetpick/warehouse/model.h"
