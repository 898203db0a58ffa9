// See usb_devices.h.
#include "hal/usb_devices.h"

#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace aumer::hal {
namespace {

constexpr std::uint8_t kClassCdc = 0x02, kClassCdcData = 0x0A, kClassVideo = 0x0E, kClassVendor = 0xFF;
// Vendors whose vendor-class interfaces are USB-serial bridges: FTDI, Silicon Labs CP210x, WCH CH34x,
// Prolific.
constexpr std::uint16_t kSerialVendors[] = {0x0403, 0x10C4, 0x1A86, 0x067B};

UsbDevice describe_device(libusb_device* device) {
  UsbDevice out;
  libusb_device_descriptor descriptor{};
  if (libusb_get_device_descriptor(device, &descriptor) != 0) return out;
  out.bus = libusb_get_bus_number(device);
  out.address = libusb_get_device_address(device);
  out.vendor_id = descriptor.idVendor;
  out.product_id = descriptor.idProduct;
  std::vector<std::uint8_t> classes;
  libusb_config_descriptor* config = nullptr;
  if (libusb_get_active_config_descriptor(device, &config) == 0 ||
      libusb_get_config_descriptor(device, 0, &config) == 0) {
    for (int i = 0; i < config->bNumInterfaces; ++i)
      for (int a = 0; a < config->interface[i].num_altsetting; ++a)
        classes.push_back(config->interface[i].altsetting[a].bInterfaceClass);
    libusb_free_config_descriptor(config);
  }
  out.kind = classify_usb(descriptor.idVendor, descriptor.bDeviceClass, classes);
  std::uint8_t ports[8];
  const int depth = libusb_get_port_numbers(device, ports, sizeof ports);
  char path[64];
  int used = std::snprintf(path, sizeof path, "%u-", unsigned(out.bus));
  for (int i = 0; i < depth && used < int(sizeof path) - 5; ++i)
    used += std::snprintf(path + used, sizeof path - used, i ? ".%u" : "%u", unsigned(ports[i]));
  out.port_path = path;
  if (out.kind != UsbKind::kOther)
    out.node = usb_device_node("/sys/bus/usb/devices", out.port_path, out.kind);
  return out;
}

bool same_device(const UsbDevice& a, const UsbDevice& b) {
  return a.bus == b.bus && a.address == b.address;
}

}  // namespace

const char* to_string(UsbKind kind) {
  return kind == UsbKind::kCamera ? "camera" : kind == UsbKind::kSerial ? "serial" : "other";
}

std::string UsbDevice::describe() const {
  char text[128];
  std::snprintf(text, sizeof text, "USB %s %04x:%04x at %s%s%s", to_string(kind), vendor_id, product_id,
                port_path.c_str(), node.empty() ? "" : " -> ", node.c_str());
  return text;
}

UsbKind classify_usb(std::uint16_t vendor_id, std::uint8_t device_class,
                     const std::vector<std::uint8_t>& interface_classes) {
  auto has = [&](std::uint8_t c) {
    return std::find(interface_classes.begin(), interface_classes.end(), c) != interface_classes.end();
  };
  if (has(kClassVideo) || device_class == kClassVideo) return UsbKind::kCamera;
  if ((has(kClassCdc) && has(kClassCdcData)) || device_class == kClassCdc) return UsbKind::kSerial;
  const bool serial_vendor =
      std::find(std::begin(kSerialVendors), std::end(kSerialVendors), vendor_id) != std::end(kSerialVendors);
  if (serial_vendor && (has(kClassVendor) || device_class == kClassVendor)) return UsbKind::kSerial;
  return UsbKind::kOther;
}

std::string usb_device_node(const std::string& sysfs_usb, const std::string& port_path, UsbKind kind) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(sysfs_usb) / port_path;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return {};
  // Interfaces are the device's children ("1-1.2:1.0"); their video4linux/videoN or ttyUSBN / tty/ttyACMN.
  // "video" + digits, or "ttyUSB"/"ttyACM" + digits.
  const auto prefix_and_number = [](const std::string& name, const char* prefix) {
    const std::size_t n = std::strlen(prefix);
    return name.size() > n && name.compare(0, n, prefix) == 0 &&
           std::all_of(name.begin() + n, name.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  std::vector<std::string> found;
  for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::skip_permission_denied, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec || it.depth() > 3) {
      if (it.depth() > 3) it.disable_recursion_pending();
      continue;
    }
    const std::string name = it->path().filename().string();
    const bool match = kind == UsbKind::kCamera
                           ? prefix_and_number(name, "video")
                           : prefix_and_number(name, "ttyUSB") || prefix_and_number(name, "ttyACM");
    if (match) found.push_back(std::string("/dev/").append(name));
    if (it->is_symlink(ec)) it.disable_recursion_pending();  // sysfs links loop back up the tree
  }
  std::sort(found.begin(), found.end());  // a UVC camera's first node is the capture one
  return found.empty() ? std::string() : found.front();
}

struct UsbWatcher::Impl {
  libusb_context* context = nullptr;
  libusb_hotplug_callback_handle handle{};
  std::mutex mutex;
  std::vector<UsbEvent> pending;

  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device* device, libusb_hotplug_event event,
                                    void* user) {
    auto* self = static_cast<Impl*>(user);
    UsbEvent e;
    e.arrived = event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED;
    if (e.arrived) {
      e.device = describe_device(device);
    } else {  // the descriptor may be gone; bus and address identify it
      e.device.bus = libusb_get_bus_number(device);
      e.device.address = libusb_get_device_address(device);
    }
    std::lock_guard<std::mutex> lock(self->mutex);
    self->pending.push_back(e);
    return 0;
  }
};

UsbWatcher::UsbWatcher() : impl_(std::make_unique<Impl>()) {}

UsbWatcher::~UsbWatcher() {
  if (impl_->context) {
    if (hotplug_) libusb_hotplug_deregister_callback(impl_->context, impl_->handle);
    libusb_exit(impl_->context);
  }
}

bool usb_bus_visible(const std::vector<std::string>& roots) {
  std::error_code ignored;
  for (const std::string& root : roots)
    if (std::filesystem::exists(root, ignored)) return true;
  return false;
}

bool UsbWatcher::open(std::string& error) {
  const int status = libusb_init(&impl_->context);
  if (status != 0) {
    impl_->context = nullptr;
    error = std::string("USB discovery unavailable: ") + libusb_strerror(static_cast<libusb_error>(status));
    return false;
  }
  // libusb starts without any bus to read (a container without USB passthrough) and lists nothing, which read
  // as "nothing attached" (integrator tryout): a camera plugged in would not be seen.
  if (!usb_bus_visible()) {
    libusb_exit(impl_->context);
    impl_->context = nullptr;
    error =
        "no USB bus visible here (no /sys/bus/usb or /dev/bus/usb: a container without USB passthrough?), "
        "so USB devices cannot be listed or watched";
    return false;
  }
  known_ = list();
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
    hotplug_ = libusb_hotplug_register_callback(
                   impl_->context,
                   static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                                     LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
                   LIBUSB_HOTPLUG_NO_FLAGS, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
                   LIBUSB_HOTPLUG_MATCH_ANY, &Impl::on_hotplug, impl_.get(), &impl_->handle) == 0;
  }
  return true;
}

std::vector<UsbDevice> UsbWatcher::list() {
  std::vector<UsbDevice> out;
  if (!impl_->context) return out;
  libusb_device** devices = nullptr;
  const ssize_t count = libusb_get_device_list(impl_->context, &devices);
  for (ssize_t i = 0; i < count; ++i) {
    UsbDevice d = describe_device(devices[i]);
    if (d.kind != UsbKind::kOther) out.push_back(d);
  }
  if (devices) libusb_free_device_list(devices, 1);
  return out;
}

std::vector<UsbEvent> UsbWatcher::poll(std::uint64_t now_us) {
  std::vector<UsbEvent> events;
  if (!impl_->context) return events;
  if (hotplug_) {
    timeval zero{0, 0};
    libusb_handle_events_timeout_completed(impl_->context, &zero, nullptr);
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (UsbEvent& e : impl_->pending) {
      if (e.arrived) {
        if (e.device.kind == UsbKind::kOther) continue;
        known_.push_back(e.device);
        events.push_back(e);
      } else {
        const auto it = std::find_if(known_.begin(), known_.end(),
                                     [&](const auto& k) { return same_device(k, e.device); });
        if (it == known_.end()) continue;  // not one of ours
        e.device = *it;
        known_.erase(it);
        events.push_back(e);
      }
    }
    impl_->pending.clear();
    return events;
  }
  if (now_us - last_scan_us_ < 2000000) return events;
  last_scan_us_ = now_us;
  const std::vector<UsbDevice> now = list();
  for (const auto& d : now)
    if (std::none_of(known_.begin(), known_.end(), [&](const auto& k) { return same_device(k, d); }))
      events.push_back({true, d});
  for (const auto& k : known_)
    if (std::none_of(now.begin(), now.end(), [&](const auto& d) { return same_device(k, d); }))
      events.push_back({false, k});
  known_ = now;
  return events;
}

}  // namespace aumer::hal
