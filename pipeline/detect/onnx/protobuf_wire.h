// The protobuf wire format, walked by hand: a message is a sequence of
// (tag, value) fields, tag = number << 3 | wire type. Shared by the ONNX
// Clip rewrite (which copies bytes) and the ONNX graph reader (which reads
// them). Every length is checked against the bytes that are there.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace motiontrack::wire {

// The bytes are not a well-formed protobuf message (or not the expected one).
struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum Wire : int { kVarint = 0, kFixed64 = 1, kBytes = 2, kFixed32 = 5 };

struct Field {
  uint32_t number = 0;
  int wire = 0;
  uint64_t varint = 0;    // kVarint
  std::string_view value; // kBytes: the payload; fixed: its bytes
  std::string_view whole; // the field as it was, tag included
};

uint64_t read_varint(std::string_view in, size_t& pos);
// The message's fields in order; throws FormatError on truncation, a field
// running past the end, an invalid number or an unknown wire type.
std::vector<Field> parse(std::string_view in);

void write_varint(std::string& out, uint64_t v);
void write_tag(std::string& out, uint32_t number, int wire);
void write_bytes(std::string& out, uint32_t number, std::string_view payload);

// The first length-delimited field with this number, or "".
std::string_view first_bytes(const std::vector<Field>& fields, uint32_t number);

} // namespace motiontrack::wire
