// The simulator process's side of the link (runtime/world_link.h): every byte the code process
// sends is untrusted, and the simulator process reads them with link::serve against its world.
// The input is written to the code process's end of a socket pair, which is then closed; serve
// must end (never hang, never crash, whatever the calls, indexes, numbers and lengths), a report
// it accepts is never larger than k_max_report, and the world stays a valid scene afterwards.
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <thread>

#include "repo_format/records.h"
#include "runtime/world_link.h"
#include "sim/world.h"
#include "tests/fuzz/fuzz_support.h"

using namespace skl;

namespace {

format::Scene scene() {
  format::Scene s;
  for (int i = 0; i < 2; ++i) {
    format::SceneObject o;
    o.id = i ? "red_block_1" : "blue_block_1";
    o.type = "block";
    o.color = i ? "red" : "blue";
    o.size = {0.04, 0.04, 0.04};
    o.position = {0.5, i ? 0.1 : -0.1, 0.02};
    s.objects.push_back(o);
  }
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  auto world = sim::World::create(scene());
  if (!world) std::abort();
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) std::abort();
  // The code process: the input, then its end closed; replies are read and dropped.
  std::thread code([&] {
    size_t off = 0;
    while (off < size) {
      ssize_t w = ::send(sv[1], data + off, size - off, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (w > 0) {
        off += static_cast<size_t>(w);
        continue;
      }
      char sink[65536];
      if (::recv(sv[1], sink, sizeof sink, MSG_DONTWAIT) <= 0 && w < 0 && errno != EAGAIN) break;
    }
    ::shutdown(sv[1], SHUT_WR);
    char sink[65536];
    while (::recv(sv[1], sink, sizeof sink, 0) > 0) {
    }
  });
  runtime::link::ServeOptions o;  // no code_pid: nothing to signal here
  runtime::link::Served served = runtime::link::serve(*world, sv[0], o);
  ::close(sv[0]);
  code.join();
  ::close(sv[1]);
  SKL_FUZZ_REQUIRE(served.report.size() <= runtime::link::k_max_report, std::to_string(served.report.size()));
  format::Scene after = world->scene();
  SKL_FUZZ_REQUIRE(after.objects.size() == 2, "the world lost objects");
  for (const auto& ob : after.objects)
    for (double c : ob.position) SKL_FUZZ_REQUIRE(std::isfinite(c), "a position is not finite");
  return 0;
}
