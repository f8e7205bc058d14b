#pragma once
// The real transport: hidapi's hidraw backend (the only one that sees
// Bluetooth remotes). Also finds remotes and tells when the kernel's own
// hid-wiimote driver holds one (it would keep rewriting the reporting mode).

#include <memory>
#include <vector>

#include "capture_node/hid/hid_transport.h"

namespace posewatch {

struct RemoteInfo {
  std::string path;     // /dev/hidrawN
  std::string serial;   // the Bluetooth address
  std::string product;  // "Nintendo RVL-CNT-01" or "...-TR"
  uint16_t product_id = 0;
};

// Every Wii Remote hidapi sees (vendor 0x057E, product 0x0306 or 0x0330,
// and a product string that says so).
Result<std::vector<RemoteInfo>> FindRemotes();

// When the kernel's hid-wiimote driver is bound to PATH, what to do about it;
// empty otherwise.
std::string KernelDriverAdvice(const std::string& path);

Result<std::unique_ptr<HidTransport>> OpenHidapiTransport(const RemoteInfo& remote);

}  // namespace posewatch
