// Chat-completions and embeddings answers (engine/llm.cpp): the JSON body a server, or a
// cassette, sends back is the model's and the network's, not ours. The input is the answer; it
// is served through the replay provider (a one-exchange cassette written per input), which runs
// the same parsing as an HTTP answer after its JSON is read: choices, message content, indexes,
// usage; embedding vectors, dimensions and indexes. Any answer gives a response or an Error.
#include <fstream>

#include "engine/llm.h"
#include "repo_format/json_io.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;
using format::Json;

namespace {

const std::vector<std::string> k_inputs = {"put the blue block left of the red one", "stack them"};

engine::ChatRequest chat_request() {
  engine::ChatRequest r;
  r.messages = {{"system", "You write robot skills."}, {"user", "place the block"}};
  return r;
}

// The request bodies LlmClient builds for chat_request() and k_inputs (engine/llm.cpp), so the
// cassette's lines match them.
Json chat_body() {
  Json messages = Json::array();
  for (const auto& m : chat_request().messages) messages.push_back({{"role", m.role}, {"content", m.content}});
  return {{"model", "fuzz-model"}, {"messages", messages}, {"temperature", 0.0}, {"n", 1}};
}
Json embed_body() { return {{"model", "fuzz-embed"}, {"input", k_inputs}}; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  std::string_view text = fuzz::text_of(data, size);
  Json answer = Json::parse(text.begin(), text.end(), nullptr, false);
  if (answer.is_discarded() || !answer.is_object()) return 0;  // judged before parsing; no answer
  static const std::string path = fuzz::scratch_dir() + "/cassette.jsonl";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << Json{{"endpoint", "chat/completions"}, {"request", chat_body()}, {"response", answer}}.dump() << "\n";
    out << Json{{"endpoint", "embeddings"}, {"request", embed_body()}, {"response", answer}}.dump() << "\n";
  }
  engine::LlmConfig config;
  config.provider = "replay";
  config.cassette = path;
  config.model = "fuzz-model";
  config.embed_model = "fuzz-embed";
  auto client = engine::LlmClient::create(config);
  SKL_FUZZ_REQUIRE(client, client ? std::string() : client.error().message);

  auto chat = client->chat(chat_request());
  if (chat) {
    SKL_FUZZ_REQUIRE(!chat->choices.empty(), answer.dump());
  } else {
    SKL_FUZZ_REQUIRE(!chat.error().message.empty(), answer.dump());
  }
  auto emb = client->embed(k_inputs);
  if (emb) {
    SKL_FUZZ_REQUIRE(emb->vectors.size() == k_inputs.size(), answer.dump());
    for (const auto& v : emb->vectors) SKL_FUZZ_REQUIRE(!v.empty() && v.size() == emb->vectors[0].size(), answer.dump());
  }
  return 0;
}
