#pragma once
// Little-endian binary encoding for the project's own versioned files
// (database cache, capture logs). The reader is bounds-checked: a truncated
// or corrupt file gives an error, never a read past the end or a huge
// allocation.

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "common/util/result.h"

namespace posewatch {

class BinaryWriter {
 public:
  template <class T>
  requires std::is_trivially_copyable_v<T>
  void Put(const T& v) {
    const size_t at = out_.size();
    out_.resize(at + sizeof(T));
    std::memcpy(out_.data() + at, &v, sizeof(T));
  }
  void PutString(std::string_view s) {
    Put<uint64_t>(s.size());
    out_.append(s);
  }
  template <class T>
  requires std::is_trivially_copyable_v<T>
  void PutVector(const std::vector<T>& v) {
    Put<uint64_t>(v.size());
    if (!v.empty()) out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void PutBytes(std::string_view bytes) { out_.append(bytes); }

  size_t size() const { return out_.size(); }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

class BinaryReader {
 public:
  explicit BinaryReader(std::string_view data) : data_(data) {}

  template <class T>
  requires std::is_trivially_copyable_v<T>
  bool Get(T* v) {
    if (remaining() < sizeof(T)) return Fail(sizeof(T));
    std::memcpy(v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetString(std::string* s) {
    uint64_t n = 0;
    if (!Get(&n)) return false;
    if (n > remaining()) return Fail(n);
    s->assign(data_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  template <class T>
  requires std::is_trivially_copyable_v<T>
  bool GetVector(std::vector<T>* v) {
    uint64_t n = 0;
    if (!Get(&n)) return false;
    if (n > remaining() / sizeof(T)) return Fail(n * sizeof(T));
    v->resize(n);
    if (n > 0) std::memcpy(v->data(), data_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  bool GetBytes(size_t n, std::string_view* out) {
    if (n > remaining()) return Fail(n);
    *out = data_.substr(pos_, n);
    pos_ += n;
    return true;
  }

  size_t position() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  bool failed() const { return failed_; }
  // Why the last read failed, with the byte offset.
  const std::string& failure() const { return failure_; }

 private:
  bool Fail(uint64_t wanted) {
    failed_ = true;
    failure_ = "truncated at byte " + std::to_string(pos_) + ": " + std::to_string(wanted) +
               " bytes wanted, " + std::to_string(remaining()) + " left";
    return false;
  }

  std::string_view data_;
  size_t pos_ = 0;
  bool failed_ = false;
  std::string failure_;
};

}  // namespace posewatch
