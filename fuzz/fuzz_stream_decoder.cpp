// libFuzzer entry point for the live-stream decoder (stream/protocol.hpp):
// any datagram must decode or return a DecodeError, never crash or read out
// of bounds; whatever decodes must encode again into a datagram that decodes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/stream/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace omc::stream;
  Message m;
  MessageType type{};
  std::uint32_t session = 0;
  (void)peek_header(std::span(data, size), type, session);
  if (decode(std::span(data, size), m) != DecodeError::ok) return 0;
  std::vector<std::uint8_t> again;
  try {
    encode(m, again);
  } catch (const omc::Error&) {
    std::abort();  // the decoder accepted something the encoder refuses
  }
  Message twice;
  if (decode(again, twice) != DecodeError::ok) std::abort();
  return 0;
}
