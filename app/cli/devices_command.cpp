// `aumer devices`: what libusb sees (hal/usb_devices), as JSON Lines.
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>

#include "app/cli/commands.h"
#include "app/log/json_text.h"
#include "hal/usb_devices.h"

namespace aumer::app {
namespace {

nlohmann::ordered_json to_json(const hal::UsbDevice& d) {
  char id[16];
  std::snprintf(id, sizeof id, "%04x:%04x", d.vendor_id, d.product_id);
  return {{"kind", hal::to_string(d.kind)},
          {"id", id},
          {"bus", d.bus},
          {"address", d.address},
          {"port", d.port_path},
          {"node", d.node}};
}

std::uint64_t monotonic_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int run_devices(double watch_s) {
  hal::UsbWatcher watcher;
  std::string error;
  if (!watcher.open(error)) {
    std::fprintf(stderr, "aumer devices: %s\n", error.c_str());
    return 1;
  }
  const auto devices = watcher.list();
  for (const auto& d : devices)
    std::printf("%s\n", json_text(to_json(d)).c_str());
  std::fflush(stdout);
  // Nothing attached: stdout stays empty (valid, empty JSON Lines) and stderr says so.
  if (devices.empty()) std::fprintf(stderr, "aumer devices: no USB cameras or USB-serial bridges attached\n");
  if (watch_s <= 0) return 0;
  std::fprintf(stderr, "aumer devices: watching for %.0f s (%s)\n", watch_s,
               watcher.hotplug() ? "hot-plug" : "polling every 2 s");
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(watch_s);
  while (std::chrono::steady_clock::now() < end) {
    for (const auto& e : watcher.poll(monotonic_us())) {
      auto line = to_json(e.device);
      line["event"] = e.arrived ? "arrived" : "removed";
      std::printf("%s\n", json_text(line).c_str());
      std::fflush(stdout);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return 0;
}

}  // namespace aumer::app
