// SHA-256 as 64 lowercase hex digits: the one digest skl computes itself (git's object ids come
// from libgit2). Used for LLM request fingerprints (engine/llm.cpp), the embedding cache keys
// (engine/retrieval.cpp) and the prompt versions in commit trailers (prompts/). OpenSSL's libcrypto
// underneath, which libcurl already brings.
#pragma once

#include <string>
#include <string_view>

namespace skl::format {

std::string sha256_hex(std::string_view data);

}  // namespace skl::format
