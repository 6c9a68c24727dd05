#include "session_codec.hpp"

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {
namespace {

void put_varint(std::string& out, std::size_t v) {
  while (v >= 0x80) {
    out += static_cast<char>((v & 0x7f) | 0x80);
    v >>= 7;
  }
  out += static_cast<char>(v);
}

[[noreturn]] void corrupt(std::string_view store) {
  throw StoreError(std::string(store) + ": corrupt session set");
}

std::size_t get_varint(std::string_view& in, std::string_view store) {
  std::size_t v = 0;
  for (int shift = 0; !in.empty() && shift < 64; shift += 7) {
    const auto byte = static_cast<unsigned char>(in.front());
    in.remove_prefix(1);
    v |= static_cast<std::size_t>(byte & 0x7f) << shift;
    if (byte < 0x80) return v;
  }
  corrupt(store);
}

}  // namespace

std::string encode_sessions(const std::vector<std::string>& sessions) {
  std::string out;
  std::string_view previous;
  for (const std::string& s : sessions) {
    std::size_t shared = 0;
    while (shared < previous.size() && shared < s.size() && previous[shared] == s[shared]) {
      ++shared;
    }
    put_varint(out, shared);
    put_varint(out, s.size() - shared);
    out.append(s, shared);
    previous = s;
  }
  return out;
}

std::vector<std::string> decode_sessions(std::string_view blob, std::string_view store) {
  std::vector<std::string> out;
  while (!blob.empty()) {
    const std::size_t shared = get_varint(blob, store);
    const std::size_t suffix = get_varint(blob, store);
    if ((!out.empty() ? out.back().size() : 0) < shared || blob.size() < suffix) corrupt(store);
    std::string s = out.empty() ? std::string() : out.back().substr(0, shared);
    s.append(blob.substr(0, suffix));
    blob.remove_prefix(suffix);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace clearcert::calibration
