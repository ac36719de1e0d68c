#include "nlinkrl/io/policy_archive.hpp"

#include <zlib.h>

#include <cstring>
#include <memory>
#include <utility>

#include <fmt/format.h>

namespace nlinkrl {
namespace {

std::uint32_t u16(const std::string& b, std::uint64_t at) {
  return static_cast<std::uint8_t>(b[at]) | static_cast<std::uint32_t>(static_cast<std::uint8_t>(b[at + 1])) << 8;
}
std::uint32_t u32(const std::string& b, std::uint64_t at) { return u16(b, at) | u16(b, at + 2) << 16; }

}  // namespace

std::optional<ZipArchive> ZipArchive::parse(std::string bytes) {
  ZipArchive z;
  z.bytes_ = std::move(bytes);
  const std::string& b = z.bytes_;
  if (b.size() < 22) return std::nullopt;
  // The end-of-central-directory record: within the last 22 + 65535 bytes (its comment).
  std::uint64_t eocd = std::string::npos;
  const std::uint64_t lowest = b.size() > 22 + 65535 ? b.size() - 22 - 65535 : 0;
  for (std::uint64_t i = b.size() - 22 + 1; i-- > lowest;)
    if (u32(b, i) == 0x06054b50u) {
      eocd = i;
      break;
    }
  if (eocd == std::string::npos) return std::nullopt;
  const std::uint32_t count = u16(b, eocd + 10), cd_size = u32(b, eocd + 12), cd_offset = u32(b, eocd + 16);
  if (count == 0xffff || cd_offset == 0xffffffffu || std::uint64_t{cd_offset} + cd_size > eocd) return std::nullopt;
  std::uint64_t at = cd_offset;
  std::string top;  // the archive's one top folder
  for (std::uint32_t i = 0; i < count; ++i) {
    if (at + 46 > eocd || u32(b, at) != 0x02014b50u) return std::nullopt;
    Entry e;
    e.method = static_cast<std::uint16_t>(u16(b, at + 10));
    e.crc = u32(b, at + 16);
    e.compressed = u32(b, at + 20);
    e.size = u32(b, at + 24);
    const std::uint32_t name_len = u16(b, at + 28), extra_len = u16(b, at + 30), comment_len = u16(b, at + 32);
    const std::uint64_t local = u32(b, at + 42);
    if (at + 46 + name_len > eocd) return std::nullopt;
    std::string name = b.substr(at + 46, name_len);
    at += 46 + name_len + extra_len + comment_len;
    if (e.compressed == 0xffffffffu || e.size == 0xffffffffu || local == 0xffffffffu) return std::nullopt;  // zip64
    if (local + 30 > b.size() || u32(b, local) != 0x04034b50u) return std::nullopt;
    e.offset = local + 30 + u16(b, local + 26) + u16(b, local + 28);
    if (e.offset + e.compressed > b.size()) return std::nullopt;
    const auto slash = name.find('/');
    if (slash == std::string::npos) return std::nullopt;
    if (top.empty()) top = name.substr(0, slash);
    if (name.compare(0, slash, top) != 0) return std::nullopt;
    z.entries_[name.substr(slash + 1)] = e;
  }
  return z;
}

std::uint64_t ZipArchive::size(const std::string& name) const {
  const auto it = entries_.find(name);
  return it == entries_.end() ? 0 : it->second.size;
}

std::optional<std::string> ZipArchive::read(const std::string& name) const {
  const auto it = entries_.find(name);
  if (it == entries_.end()) return std::nullopt;
  const Entry& e = it->second;
  std::string out;
  if (e.method == 0) {
    if (e.compressed != e.size) return std::nullopt;
    out = bytes_.substr(e.offset, e.size);
  } else if (e.method == 8) {
    if (e.size > 1032 * e.compressed + 1024) return std::nullopt;  // beyond deflate's largest ratio
    out.resize(e.size);
    z_stream s{};
    if (inflateInit2(&s, -MAX_WBITS) != Z_OK) return std::nullopt;  // raw deflate
    s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes_.data() + e.offset));
    s.avail_in = static_cast<uInt>(e.compressed);
    s.next_out = reinterpret_cast<Bytef*>(out.data());
    s.avail_out = static_cast<uInt>(out.size());
    const int rc = inflate(&s, Z_FINISH);
    const bool ok = rc == Z_STREAM_END && s.total_out == e.size;
    inflateEnd(&s);
    if (!ok) return std::nullopt;
  } else {
    return std::nullopt;
  }
  const auto crc = crc32(0L, reinterpret_cast<const Bytef*>(out.data()), static_cast<uInt>(out.size()));
  if (crc != e.crc) return std::nullopt;
  return out;
}

const ArchiveTensor* ArchiveModule::find(const std::string& name) const {
  for (const auto& [n, t] : tensors)
    if (n == name) return &t;
  return nullptr;
}

namespace {

// The values of LibTorch's module pickles: what protocol 2 with its own classes needs.
struct Value {
  enum class Type { kNone, kBool, kInt, kText, kTuple, kDict, kGlobal, kObject, kTensor, kStorage, kMark } type =
      Type::kNone;
  std::int64_t i = 0;
  std::string text;  // kText, kGlobal ("module name"), kObject (class), kStorage (dtype)
  std::vector<std::shared_ptr<Value>> items;  // kTuple; kDict: key, value, key, value...
  std::shared_ptr<ArchiveTensor> tensor;
  std::string key;  // kStorage: its record data/<key>
  std::int64_t numel = 0;  // kStorage
};
using V = std::shared_ptr<Value>;

V make(Value::Type t) {
  auto v = std::make_shared<Value>();
  v->type = t;
  return v;
}

struct Unpickler {
  const std::string& b;
  const ZipArchive& zip;
  std::string why;
  bool truncated = false;
  size_t at = 0;
  std::vector<V> stack;
  std::map<std::uint32_t, V> memo;

  bool fail(const std::string& w) {
    if (why.empty()) why = w;
    return false;
  }
  bool need(size_t n) { return at + n <= b.size() || fail("data.pkl ends early"); }
  std::uint32_t le(size_t n) {
    std::uint32_t v = 0;
    for (size_t k = 0; k < n; ++k) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b[at + k])) << (8 * k);
    at += n;
    return v;
  }
  V pop() {
    if (stack.empty()) return nullptr;
    V v = stack.back();
    stack.pop_back();
    return v;
  }
  // The items above the topmost mark (which is removed).
  bool pop_mark(std::vector<V>& items) {
    for (size_t k = stack.size(); k-- > 0;)
      if (stack[k]->type == Value::Type::kMark) {
        items.assign(stack.begin() + static_cast<long>(k) + 1, stack.end());
        stack.resize(k);
        return true;
      }
    return fail("data.pkl has no mark");
  }
  V tuple(std::vector<V> items) {
    V t = make(Value::Type::kTuple);
    t->items = std::move(items);
    return t;
  }

  // torch._utils._rebuild_tensor_v2(storage, offset, size, stride, requires_grad, hooks)
  bool rebuild_tensor(const V& args) {
    if (args->type != Value::Type::kTuple || args->items.size() < 4) return fail("a tensor of another form");
    const V& storage = args->items[0];
    const V& offset = args->items[1];
    const V& size = args->items[2];
    const V& stride = args->items[3];
    if (storage->type != Value::Type::kStorage || offset->type != Value::Type::kInt || size->type != Value::Type::kTuple ||
        stride->type != Value::Type::kTuple)
      return fail("a tensor of another form");
    auto t = std::make_shared<ArchiveTensor>();
    t->float64 = storage->text == "DoubleStorage";
    std::int64_t numel = 1, expect = 1;
    std::vector<std::int64_t> strides;
    for (const V& d : size->items) {
      if (d->type != Value::Type::kInt || d->i < 0) return fail("a tensor size");
      if (d->i > 0 && numel > storage->numel / d->i) return fail("a tensor beyond its storage");  // no overflow
      t->shape.push_back(d->i);
      numel *= d->i;
    }
    for (const V& s : stride->items) {
      if (s->type != Value::Type::kInt) return fail("a tensor stride");
      strides.push_back(s->i);
    }
    if (strides.size() != t->shape.size()) return fail("a tensor stride");
    for (size_t k = t->shape.size(); k-- > 0;) {  // contiguous only
      if (t->shape[k] != 1 && strides[k] != expect) return fail("a non-contiguous tensor");
      expect *= t->shape[k];
    }
    const std::int64_t width = t->float64 ? 8 : 4;
    if (offset->i < 0 || offset->i + numel > storage->numel) return fail("a tensor beyond its storage");
    const std::string record = "data/" + storage->key;
    if (!zip.has(record)) return fail("a tensor without its record");
    if (zip.size(record) < static_cast<std::uint64_t>(storage->numel * width)) {
      truncated = true;
      return fail("a truncated tensor record");
    }
    const auto bytes = zip.read(record);
    if (!bytes) return fail("a damaged tensor record");
    t->values.resize(static_cast<size_t>(numel));
    const char* p = bytes->data() + offset->i * width;
    for (std::int64_t k = 0; k < numel; ++k) {
      if (t->float64) {
        double d;
        std::memcpy(&d, p + k * 8, 8);
        t->values[static_cast<size_t>(k)] = d;
      } else {
        float f;
        std::memcpy(&f, p + k * 4, 4);
        t->values[static_cast<size_t>(k)] = f;
      }
    }
    V v = make(Value::Type::kTensor);
    v->tensor = std::move(t);
    stack.push_back(v);
    return true;
  }

  bool run() {
    while (need(1)) {
      const auto op = static_cast<std::uint8_t>(b[at++]);
      switch (op) {
        case 0x80:  // PROTO
          if (!need(1)) return false;
          ++at;
          break;
        case 'c': {  // GLOBAL "module\nname\n"
          const size_t nl1 = b.find('\n', at), nl2 = nl1 == std::string::npos ? nl1 : b.find('\n', nl1 + 1);
          if (nl2 == std::string::npos) return fail("data.pkl ends early");
          V g = make(Value::Type::kGlobal);
          g->text = b.substr(at, nl1 - at) + " " + b.substr(nl1 + 1, nl2 - nl1 - 1);
          at = nl2 + 1;
          stack.push_back(g);
          break;
        }
        case 'q':  // BINPUT
          if (!need(1) || stack.empty()) return fail("data.pkl memo");
          memo[le(1)] = stack.back();
          break;
        case 'r':  // LONG_BINPUT
          if (!need(4) || stack.empty()) return fail("data.pkl memo");
          memo[le(4)] = stack.back();
          break;
        case 'h':
        case 'j': {  // BINGET, LONG_BINGET
          if (!need(op == 'h' ? 1 : 4)) return false;
          const auto it = memo.find(le(op == 'h' ? 1 : 4));
          if (it == memo.end()) return fail("data.pkl memo");
          stack.push_back(it->second);
          break;
        }
        case ')':
          stack.push_back(tuple({}));
          break;
        case '}':
          stack.push_back(make(Value::Type::kDict));
          break;
        case '(':
          stack.push_back(make(Value::Type::kMark));
          break;
        case 'X': {  // BINUNICODE
          if (!need(4)) return false;
          const std::uint32_t n = le(4);
          if (!need(n)) return false;
          V t = make(Value::Type::kText);
          t->text = b.substr(at, n);
          at += n;
          stack.push_back(t);
          break;
        }
        case 'K':
        case 'M':
        case 'J': {  // BININT1, BININT2, BININT
          const size_t n = op == 'K' ? 1 : op == 'M' ? 2 : 4;
          if (!need(n)) return false;
          V v = make(Value::Type::kInt);
          const std::uint32_t raw = le(n);
          v->i = n == 4 ? static_cast<std::int32_t>(raw) : static_cast<std::int64_t>(raw);
          stack.push_back(v);
          break;
        }
        case 0x88:
        case 0x89: {  // NEWTRUE, NEWFALSE
          V v = make(Value::Type::kBool);
          v->i = op == 0x88;
          stack.push_back(v);
          break;
        }
        case 'N':
          stack.push_back(make(Value::Type::kNone));
          break;
        case 't': {
          std::vector<V> items;
          if (!pop_mark(items)) return false;
          stack.push_back(tuple(std::move(items)));
          break;
        }
        case 0x85:
        case 0x86:
        case 0x87: {  // TUPLE1..3
          const size_t n = op - 0x84u;
          if (stack.size() < n) return fail("data.pkl stack");
          std::vector<V> items(stack.end() - static_cast<long>(n), stack.end());
          stack.resize(stack.size() - n);
          stack.push_back(tuple(std::move(items)));
          break;
        }
        case 'Q': {  // BINPERSID: ('storage', torch.<Type>Storage, key, location, numel)
          V pid = pop();
          if (!pid || pid->type != Value::Type::kTuple || pid->items.size() != 5 ||
              pid->items[0]->type != Value::Type::kText || pid->items[0]->text != "storage" ||
              pid->items[1]->type != Value::Type::kGlobal || pid->items[2]->type != Value::Type::kText ||
              pid->items[4]->type != Value::Type::kInt)
            return fail("a persistent id of another form");
          const std::string& dtype = pid->items[1]->text;
          if (dtype != "torch FloatStorage" && dtype != "torch DoubleStorage")
            return fail(fmt::format("a storage of type '{}'", dtype));
          // At most what a policy file can hold (kMaxPolicyInput bytes): no overflow below.
          if (pid->items[4]->i < 0 || pid->items[4]->i > (std::int64_t{1} << 32)) return fail("a storage size");
          V s = make(Value::Type::kStorage);
          s->text = dtype.substr(6);
          s->key = pid->items[2]->text;
          s->numel = pid->items[4]->i;
          stack.push_back(s);
          break;
        }
        case 'R': {  // REDUCE
          V args = pop(), fn = pop();
          if (!args || !fn || fn->type != Value::Type::kGlobal) return fail("data.pkl reduce");
          if (fn->text == "collections OrderedDict") {
            stack.push_back(make(Value::Type::kDict));
          } else if (fn->text == "torch._utils _rebuild_tensor_v2") {
            if (!rebuild_tensor(args)) return false;
          } else {
            return fail(fmt::format("a call of '{}'", fn->text));
          }
          break;
        }
        case 0x81: {  // NEWOBJ
          V args = pop(), cls = pop();
          if (!args || !cls || cls->type != Value::Type::kGlobal || cls->text.rfind("__torch__ ", 0) != 0)
            return fail("an object of another form");
          V o = make(Value::Type::kObject);
          o->text = cls->text;
          stack.push_back(o);
          break;
        }
        case 's':
        case 'u': {  // SETITEM, SETITEMS
          std::vector<V> items;
          if (op == 's') {
            if (stack.size() < 3) return fail("data.pkl stack");
            items.assign(stack.end() - 2, stack.end());
            stack.resize(stack.size() - 2);
          } else if (!pop_mark(items)) {
            return false;
          }
          if (stack.empty() || stack.back()->type != Value::Type::kDict || items.size() % 2) return fail("data.pkl dict");
          for (auto& v : items) stack.back()->items.push_back(v);
          break;
        }
        case 'b': {  // BUILD: the object's attributes
          V state = pop();
          if (!state || stack.empty() || state->type != Value::Type::kDict || stack.back()->type != Value::Type::kObject)
            return fail("data.pkl build");
          stack.back()->items = state->items;
          break;
        }
        case '.':
          return true;
        default:
          return fail(fmt::format("pickle opcode 0x{:02x}", op));
      }
    }
    return false;
  }
};

}  // namespace

std::optional<ArchiveModule> read_archive_module(const ZipArchive& zip, std::string* why, bool* truncated) {
  const auto pkl = zip.read("data.pkl");
  if (!pkl) {
    if (why) *why = "no readable data.pkl";
    return std::nullopt;
  }
  Unpickler u{*pkl, zip, {}, false, 0, {}, {}};
  const bool ok = u.run();
  if (truncated) *truncated = u.truncated;
  if (!ok || u.stack.size() != 1 || u.stack.back()->type != Value::Type::kObject) {
    if (why) *why = u.why.empty() ? "data.pkl is not one module" : "data.pkl has " + u.why;
    return std::nullopt;
  }
  const V& obj = u.stack.back();
  ArchiveModule m;
  m.class_name = obj->text;
  m.class_name[m.class_name.find(' ')] = '.';
  for (size_t k = 0; k + 1 < obj->items.size(); k += 2) {
    const V& key = obj->items[k];
    const V& value = obj->items[k + 1];
    if (key->type != Value::Type::kText || value->type != Value::Type::kTensor) {
      if (why) *why = "a module attribute that is not a tensor";
      return std::nullopt;
    }
    m.tensors.emplace_back(key->text, *value->tensor);
  }
  return m;
}

}  // namespace nlinkrl
