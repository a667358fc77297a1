// SPDX-License-Identifier: Apache-2.0
// The Thorlabs Kurios LCTF controller's command line (KURIOS-VB1 manual rev G §5.3–5.4): 115200 8N1,
// "Keyword=argument" sets and "Keyword?" queries ending in CR, answers as "Keyword=value" lines, then the
// prompt '>'; CMD_NOT_DEFINED for a command it does not know. Each exchange reads up to the prompt, so an
// answer is never mistaken for the next one's. After a garbled answer (bytes that are not printable ASCII,
// a missing keyword) the input is cleared and the exchange sent once more; silence is Unavailable. Which
// keywords come from the manual pages and which from other public code is in docs/drivers/kurios.md.
#pragma once

#include <chrono>
#include <functional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/base/clock.h"
#include "drivers/transport/serial_link.h"

namespace mvhsi::drivers {

struct KuriosTiming {
  std::chrono::nanoseconds answer_timeout = std::chrono::seconds(1);
  std::chrono::nanoseconds status_poll = std::chrono::milliseconds(500);
  std::chrono::nanoseconds ready_timeout = std::chrono::seconds(300);  // warm-up to the set temperature
};

struct KuriosIdentity {
  std::string text{};  // "THORLABS KURIOS-VB1 SN-… HWx.x FWx.x CN-…"
  std::string model{};
  std::string head_serial{};
  std::string firmware{};
};

enum class KuriosState { Initialising = 0, WarmingUp = 1, Ready = 2 };
// BW= codes; the same codes are the bits of OH?'s lower byte.
enum class KuriosBandwidth { Black = 1, Wide = 2, Medium = 4, Narrow = 8 };
// OM= codes.
enum class KuriosOutputMode { Manual = 1, SequenceInternal = 2, SequenceExternal = 3 };

std::string_view toString(KuriosState state);

class KuriosProtocol {
 public:
  KuriosProtocol(transport::SerialLink& link, Clock& clock, std::string who, KuriosTiming timing);

  // One exchange: `statement` + CR, the answer lines up to the prompt.
  StatusOr<std::vector<std::string>> exchange(std::string_view statement);
  // "KEY?" → the value of the "KEY=value" answer line.
  StatusOr<std::string> get(std::string_view keyword);
  // "KEY=value": the prompt alone is success.
  Status set(std::string_view keyword, std::string_view value);

  // A bare CR: whatever half command a previous client left is answered (CMD_NOT_DEFINED) and forgotten.
  Status flush();
  StatusOr<KuriosIdentity> identify();
  StatusOr<std::pair<double, double>> range();  // SP?: {WLmin, WLmax}
  StatusOr<KuriosState> state();
  // Polls ST? until ready; `progress` hears each state. DeadlineExceeded after ready_timeout, Aborted.
  Status waitReady(const std::function<void(KuriosState)>& progress, std::stop_token cancel);
  StatusOr<double> temperature();
  StatusOr<double> wavelength();
  Status tune(double nm);
  Status setBandwidth(KuriosBandwidth bandwidth);
  Status setOutputMode(KuriosOutputMode mode);
  // DS=0 (clear), SS=i wl interval bandwidth for i = 1…n.
  Status loadSequence(const std::vector<double>& wavelengths_nm, int interval_ms, KuriosBandwidth bandwidth);

 private:
  StatusOr<std::vector<std::string>> exchangeOnce(std::string_view statement, bool& garbled);
  StatusOr<double> number(std::string_view keyword);

  transport::SerialLink& link_;
  Clock& clock_;
  std::string who_;
  KuriosTiming timing_;
};

}  // namespace mvhsi::drivers
