// JSON text that never throws. Free text goes into aumer's JSON (paths, device names, event texts), and a
// file name is any bytes: nlohmann's dump() throws on bytes that are not UTF-8, which ended the console with
// an "internal error" and no summary line (review: a config named bad\xff.yaml). Such bytes become U+FFFD.
#pragma once

#include <string>

namespace aumer::app {

template <typename Json>
std::string json_text(const Json& json) {
  return json.dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace aumer::app
