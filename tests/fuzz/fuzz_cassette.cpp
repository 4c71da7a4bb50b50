// Cassettes (the replay provider's JSON Lines, engine/llm.cpp): a cassette can come with a shared
// repository or a bug report and is read whole, line by line, when the client is created; a
// request it does not hold gets a message naming the closest recorded one. The input is the
// cassette file. Any bytes give a client or an Error naming the line; a client answers a chat
// and an embeddings request with an answer or an Error.
#include <fstream>

#include "engine/llm.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  static const std::string path = fuzz::scratch_dir() + "/cassette.jsonl";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  engine::LlmConfig config;
  config.provider = "replay";
  config.cassette = path;
  config.model = "gpt-4o";
  config.embed_model = "text-embedding-3-small";
  auto client = engine::LlmClient::create(config);
  if (!client) {
    SKL_FUZZ_REQUIRE(client.error().message.find(path) != std::string::npos, client.error().message);
    return 0;
  }
  engine::ChatRequest r;
  r.messages = {{"system", "You write robot skills."}, {"user", "place the blue block left of the red block"}};
  (void)client->chat(r);
  (void)client->embed({"place the blue block left of the red block"});
  return 0;
}
