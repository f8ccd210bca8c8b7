#include "pipeline/detect/onnx/protobuf_wire.h"

namespace motiontrack::wire {

uint64_t read_varint(std::string_view in, size_t& pos) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (pos >= in.size())
      throw FormatError("protobuf: truncated varint");
    const auto byte = static_cast<uint8_t>(in[pos++]);
    v |= uint64_t(byte & 0x7f) << shift;
    if (!(byte & 0x80))
      return v;
  }
  throw FormatError("protobuf: varint longer than 10 bytes");
}

std::vector<Field> parse(std::string_view in) {
  std::vector<Field> fields;
  size_t pos = 0;
  while (pos < in.size()) {
    const size_t start = pos;
    const uint64_t tag = read_varint(in, pos);
    Field f;
    f.number = static_cast<uint32_t>(tag >> 3);
    f.wire = static_cast<int>(tag & 7);
    if (f.number == 0 || tag >> 3 > 0x1fffffff)
      throw FormatError("protobuf: invalid field number");
    size_t len = 0;
    switch (f.wire) {
    case kVarint:
      f.varint = read_varint(in, pos);
      break;
    case kFixed64:
      len = 8;
      break;
    case kFixed32:
      len = 4;
      break;
    case kBytes: {
      const uint64_t n = read_varint(in, pos);
      if (n > in.size() - pos)
        throw FormatError("protobuf: a field runs past the end of its message");
      len = static_cast<size_t>(n);
      break;
    }
    default:
      throw FormatError("protobuf: unsupported wire type " + std::to_string(f.wire));
    }
    if (len > in.size() - pos)
      throw FormatError("protobuf: truncated field");
    f.value = in.substr(pos, len);
    pos += len;
    f.whole = in.substr(start, pos - start);
    fields.push_back(f);
  }
  return fields;
}

void write_varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

void write_tag(std::string& out, uint32_t number, int wire) {
  write_varint(out, uint64_t(number) << 3 | uint64_t(wire));
}

void write_bytes(std::string& out, uint32_t number, std::string_view payload) {
  write_tag(out, number, kBytes);
  write_varint(out, payload.size());
  out.append(payload);
}

std::string_view first_bytes(const std::vector<Field>& fields, uint32_t number) {
  for (const Field& f : fields)
    if (f.number == number && f.wire == kBytes)
      return f.value;
  return {};
}

} // namespace motiontrack::wire
