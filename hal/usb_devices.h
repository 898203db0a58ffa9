// USB discovery and hot-plug through libusb: which USB cameras (UVC, interface class 0x0E) and USB-serial
// bridges (CDC ACM, FTDI, CP210x, CH34x, PL2303) are attached, the device nodes the kernel gave them
// (/dev/videoN, /dev/ttyUSBN, /dev/ttyACMN, found through sysfs), and their arrival and removal — from
// libusb's hot-plug callbacks where the platform has them, otherwise by comparing lists every couple of
// seconds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace aumer::hal {

enum class UsbKind { kCamera, kSerial, kOther };
const char* to_string(UsbKind kind);

struct UsbDevice {
  std::uint8_t bus = 0, address = 0;
  std::uint16_t vendor_id = 0, product_id = 0;
  UsbKind kind = UsbKind::kOther;
  std::string port_path;  // sysfs name, e.g. "1-1.2"
  std::string node;       // /dev/video0, /dev/ttyUSB0, … when the kernel has bound a driver
  std::string describe() const;
};

struct UsbEvent {
  bool arrived = false;  // false: removed
  UsbDevice device;
};

// What a device is, from its IDs and the classes of its interfaces.
UsbKind classify_usb(std::uint16_t vendor_id, std::uint8_t device_class,
                     const std::vector<std::uint8_t>& interface_classes);
// The /dev node of a device's video or tty child under `sysfs_usb` (normally /sys/bus/usb/devices).
std::string usb_device_node(const std::string& sysfs_usb, const std::string& port_path, UsbKind kind);

// Whether any of these (by default /sys/bus/usb and /dev/bus/usb) exists: without them libusb starts and
// lists nothing, as in a container without USB passthrough.
bool usb_bus_visible(const std::vector<std::string>& roots = {"/sys/bus/usb", "/dev/bus/usb"});

class UsbWatcher {
 public:
  UsbWatcher();
  ~UsbWatcher();
  // false with the reason when there is no USB to see (no libusb context, no /dev/bus/usb in a container).
  bool open(std::string& error);
  bool hotplug() const { return hotplug_; }
  // Cameras and serial bridges attached now.
  std::vector<UsbDevice> list();
  // Arrivals and removals since the last call; never blocks.
  std::vector<UsbEvent> poll(std::uint64_t now_us);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool hotplug_ = false;
  std::vector<UsbDevice> known_;
  std::uint64_t last_scan_us_ = 0;
};

}  // namespace aumer::hal
