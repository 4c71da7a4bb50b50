// Retrieval of examples and skills (SPEC §7): being written.
#include "engine/retrieval.h"
