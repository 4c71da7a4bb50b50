// Retrieval of accepted tasks and skills for prompts (SPEC §7): being written.
#pragma once
