#include "model/io/pickle.h"

#include "model/io/array.h"

#include <algorithm>
#include <bit>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

namespace haptic::pickle {

const char* kind_name(Kind k) {
  switch (k) {
    case Kind::None: return "None";
    case Kind::Bool: return "bool";
    case Kind::Int: return "int";
    case Kind::Float: return "float";
    case Kind::Str: return "str";
    case Kind::Bytes: return "bytes";
    case Kind::Tuple: return "tuple";
    case Kind::List: return "list";
    case Kind::Dict: return "dict";
    case Kind::Set: return "set";
    case Kind::Global: return "global";
    case Kind::Object: return "object";
    case Kind::PersistentId: return "persistent id";
  }
  return "?";
}

std::string Value::text() const {
  if (kind != Kind::Str) throw std::logic_error(std::string("pickle value is ") + kind_name(kind) + ", not str");
  if (!latin1) return s;
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    }
  }
  return out;
}

const Value* Value::get(const std::string& key) const {
  if (!is_dict_like()) return nullptr;
  for (const auto& [k, v] : entries)
    if (k->kind == Kind::Str && k->text() == key) return v;
  return nullptr;
}

std::string Value::describe() const {
  switch (kind) {
    case Kind::Tuple: return "tuple of " + std::to_string(items.size());
    case Kind::List: return "list of " + std::to_string(items.size());
    case Kind::Dict: return "dict of " + std::to_string(entries.size());
    case Kind::Global: return "global " + s;
    case Kind::Object: return "object " + s;
    case Kind::Str: return "str '" + text().substr(0, 40) + "'";
    case Kind::Int: return "int " + std::to_string(i);
    default: return kind_name(kind);
  }
}

Value* Tree::make(Kind k) {
  arena_.push_back(std::make_unique<Value>());
  arena_.back()->kind = k;
  return arena_.back().get();
}

namespace {

// Python 3 reads the globals of protocol 0-2 pickles through a table of Python 2 names
// (pickle's fix_imports); Python 3's pickler writes that table's reverse, so
// subprocess.Popen is stored as commands.Popen. We map names the same way, so the allow-list
// and messages speak the Python 3 names a user knows. The subset here covers the builtins,
// the data containers and the modules that can run code.
std::pair<std::string, std::string> fix_import(const std::string& m, const std::string& n) {
  static const std::pair<std::pair<const char*, const char*>, std::pair<const char*, const char*>>
      names[] = {
          {{"__builtin__", "basestring"}, {"builtins", "str"}},
          {{"__builtin__", "unicode"}, {"builtins", "str"}},
          {{"__builtin__", "long"}, {"builtins", "int"}},
          {{"__builtin__", "xrange"}, {"builtins", "range"}},
          {{"__builtin__", "unichr"}, {"builtins", "chr"}},
          {{"__builtin__", "reduce"}, {"functools", "reduce"}},
          {{"__builtin__", "intern"}, {"sys", "intern"}},
          {{"itertools", "izip"}, {"builtins", "zip"}},
          {{"itertools", "imap"}, {"builtins", "map"}},
          {{"itertools", "ifilter"}, {"builtins", "filter"}},
          {{"UserDict", "IterableUserDict"}, {"collections", "UserDict"}},
          {{"multiprocessing.forking", "Popen"}, {"multiprocessing.popen_fork", "Popen"}},
          {{"exceptions", "StandardError"}, {"builtins", "Exception"}},
      };
  for (const auto& [from, to] : names)
    if (m == from.first && n == from.second) return {to.first, to.second};
  static const std::pair<const char*, const char*> modules[] = {
      {"__builtin__", "builtins"}, {"exceptions", "builtins"}, {"copy_reg", "copyreg"},
      {"commands", "subprocess"}, {"cPickle", "pickle"}, {"UserDict", "collections"},
      {"UserList", "collections"}, {"UserString", "collections"}, {"_abcoll", "collections.abc"},
      {"StringIO", "io"}, {"cStringIO", "io"}, {"Queue", "queue"}, {"thread", "_thread"},
      {"urllib2", "urllib.request"}, {"urlparse", "urllib.parse"}, {"httplib", "http.client"},
      {"SocketServer", "socketserver"}, {"ConfigParser", "configparser"}, {"repr", "reprlib"},
      {"_elementtree", "xml.etree.ElementTree"}, {"cookielib", "http.cookiejar"},
      {"xmlrpclib", "xmlrpc.client"}, {"anydbm", "dbm"}, {"whichdb", "dbm"}};
  for (const auto& [from, to] : modules)
    if (m == from) return {to, n};
  return {m, n};
}

class Machine {
 public:
  Machine(const uint8_t* d, size_t n, const Policy& p, std::string where,
          std::function<Value*(Kind)> make)
      : d_(d), n_(n), policy_(p), where_(std::move(where)), make_(std::move(make)) {}

  const Value* run() {
    if (n_ > policy_.limits.max_input) fail("pickle is larger than the " + std::to_string(policy_.limits.max_input) + "-byte limit");
    while (true) {
      if (pos_ >= n_) fail("pickle ends without STOP (truncated?)");
      op_pos_ = pos_;
      const uint8_t op = d_[pos_++];
      if (op == '.') {  // STOP
        if (stack_.size() != 1 || !marks_.empty())
          fail("STOP with " + std::to_string(stack_.size()) + " values on the stack");
        return stack_.back();
      }
      step(op);
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(where_ + ": " + what + " (pickle offset " + std::to_string(op_pos_) + ")");
  }

  Value* make(Kind k) {
    if (++count_ > policy_.limits.max_values)
      fail("more than " + std::to_string(policy_.limits.max_values) + " values");
    return make_(k);
  }

  // --- reading the opcode stream
  const uint8_t* take(size_t k) {
    if (k > n_ - pos_) fail("truncated pickle (needs " + std::to_string(k) + " more bytes)");
    const uint8_t* p = d_ + pos_;
    pos_ += k;
    return p;
  }
  uint64_t le(size_t k) {
    const uint8_t* p = take(k);
    uint64_t v = 0;
    for (size_t j = k; j-- > 0;) v = (v << 8) | p[j];
    return v;
  }
  std::string line() {
    size_t e = pos_;
    while (e < n_ && d_[e] != '\n') ++e;
    if (e >= n_) fail("truncated pickle (unterminated text argument)");
    std::string s(reinterpret_cast<const char*>(d_ + pos_), e - pos_);
    pos_ = e + 1;
    if (!s.empty() && s.back() == '\r') s.pop_back();
    return s;
  }
  size_t length(uint64_t v) {
    if (v > n_ - pos_) fail("length " + std::to_string(v) + " runs past the end of the pickle");
    return static_cast<size_t>(v);
  }

  // --- the stack
  Value* pop() {
    if (stack_.size() <= floor()) fail("stack underflow");
    Value* v = stack_.back();
    stack_.pop_back();
    return v;
  }
  Value* top() {
    if (stack_.size() <= floor()) fail("stack underflow");
    return stack_.back();
  }
  size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }
  std::vector<Value*> pop_mark() {
    if (marks_.empty()) fail("no MARK on the stack");
    size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Value*> out(stack_.begin() + static_cast<ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return out;
  }
  void push(Value* v) { stack_.push_back(v); }

  // --- values
  Value* integer(int64_t v) {
    Value* x = make(Kind::Int);
    x->i = v;
    return x;
  }
  Value* str(std::string s, bool latin1) {
    Value* x = make(Kind::Str);
    x->s = std::move(s);
    x->latin1 = latin1;
    return x;
  }
  int64_t parse_int(const std::string& s) {
    std::string t = s;
    if (!t.empty() && t.back() == 'L') t.pop_back();
    try {
      size_t used = 0;
      long long v = std::stoll(t, &used, 10);
      if (used != t.size()) throw std::invalid_argument(t);
      return v;
    } catch (const std::out_of_range&) {
      fail("integer '" + s + "' does not fit 64 bits");
    } catch (const std::invalid_argument&) {
      fail("bad integer literal '" + s + "'");
    }
  }
  int64_t long_bytes(size_t k) {
    const uint8_t* p = take(k);
    if (k == 0) return 0;
    // Little-endian two's complement; wider than 8 bytes only when the extra bytes are sign.
    bool neg = p[k - 1] & 0x80;
    for (size_t j = 8; j < k; ++j)
      if (p[j] != (neg ? 0xff : 0x00)) fail("integer of " + std::to_string(k) + " bytes does not fit 64 bits");
    if (k > 8 && ((p[7] & 0x80) != 0) != neg) fail("integer does not fit 64 bits");
    uint64_t v = neg ? ~uint64_t{0} : 0;
    for (size_t j = std::min<size_t>(k, 8); j-- > 0;) v = (v << 8) | p[j];
    if (k < 8 && neg) v |= ~uint64_t{0} << (8 * k);
    return static_cast<int64_t>(v);
  }
  uint32_t hex(const std::string& h) {
    uint32_t v = 0;
    for (char c : h) {
      int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
            : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
      if (d < 0) fail("bad hex digits '" + h + "' in a text argument");
      v = v * 16 + static_cast<uint32_t>(d);
    }
    return v;
  }
  // Python 2 'S' opcode argument: a quoted repr with backslash escapes.
  std::string unrepr(const std::string& s) {
    if (s.size() < 2 || (s[0] != '\'' && s[0] != '"') || s.back() != s[0])
      fail("STRING argument is not quoted");
    std::string out;
    for (size_t j = 1; j + 1 < s.size(); ++j) {
      char c = s[j];
      if (c != '\\') { out += c; continue; }
      if (++j + 1 > s.size() - 1) fail("bad escape in STRING");
      char e = s[j];
      switch (e) {
        case 'n': out += '\n'; break;
        case 't': out += '\t'; break;
        case 'r': out += '\r'; break;
        case '\\': out += '\\'; break;
        case '\'': out += '\''; break;
        case '"': out += '"'; break;
        case 'x': {
          if (j + 2 >= s.size() - 1) fail("bad \\x escape in STRING");
          out += static_cast<char>(hex(s.substr(j + 1, 2)));
          j += 2;
          break;
        }
        default:
          if (e >= '0' && e <= '7') {
            int v = 0, k = 0;
            while (k < 3 && j < s.size() - 1 && s[j] >= '0' && s[j] <= '7') v = v * 8 + (s[j++] - '0'), ++k;
            --j;
            out += static_cast<char>(v);
          } else {
            out += '\\';
            out += e;
          }
      }
    }
    return out;
  }
  // 'V' opcode argument: raw-unicode-escape (\uXXXX, \UXXXXXXXX; other bytes are latin-1).
  std::string raw_unicode(const std::string& s) {
    std::string out;
    auto put = [&](uint32_t c) {
      if (c < 0x80) out += static_cast<char>(c);
      else if (c < 0x800) { out += static_cast<char>(0xc0 | (c >> 6)); out += static_cast<char>(0x80 | (c & 0x3f)); }
      else if (c < 0x10000) { out += static_cast<char>(0xe0 | (c >> 12)); out += static_cast<char>(0x80 | ((c >> 6) & 0x3f)); out += static_cast<char>(0x80 | (c & 0x3f)); }
      else { out += static_cast<char>(0xf0 | (c >> 18)); out += static_cast<char>(0x80 | ((c >> 12) & 0x3f)); out += static_cast<char>(0x80 | ((c >> 6) & 0x3f)); out += static_cast<char>(0x80 | (c & 0x3f)); }
    };
    for (size_t j = 0; j < s.size(); ++j) {
      if (s[j] == '\\' && j + 1 < s.size() && (s[j + 1] == 'u' || s[j + 1] == 'U')) {
        size_t w = s[j + 1] == 'u' ? 4 : 8;
        if (j + 2 + w > s.size()) fail("bad \\u escape in UNICODE");
        uint32_t c = hex(s.substr(j + 2, w));
        if (c > 0x10ffff) fail("code point beyond U+10FFFF in UNICODE");
        put(c);
        j += 1 + w;
      } else {
        put(static_cast<unsigned char>(s[j]));
      }
    }
    return out;
  }

  Value* global(const std::string& module_in, const std::string& name_in) {
    auto [module, name] = proto_ < 3 ? fix_import(module_in, name_in)
                                     : std::pair<std::string, std::string>{module_in, name_in};
    if (!policy_.allow || !policy_.allow(module, name))
      fail("refused global '" + module + "." + name +
           "': it is not on the allow-list of data-only classes, and loading it could run "
           "code" + (policy_.refusal_hint.empty() ? "" : "; " + policy_.refusal_hint));
    Value* g = make(Kind::Global);
    g->s = module + "." + name;
    return g;
  }
  Value* object(Value* callable, Value* args, const char* how) {
    if (callable->kind != Kind::Global)
      fail(std::string(how) + " applies a " + callable->describe() + ", not an allowed global");
    if (args->kind != Kind::Tuple) fail(std::string(how) + " arguments are a " + args->describe() + ", not a tuple");
    Value* o = make(Kind::Object);
    o->s = callable->s;
    o->args = args;
    return o;
  }
  Value* tuple(std::vector<Value*> xs) {
    Value* t = make(Kind::Tuple);
    t->items.assign(xs.begin(), xs.end());
    return t;
  }
  void set_item(Value* target, Value* k, Value* v) {
    if (!target->is_dict_like()) fail("SETITEM on a " + target->describe());
    target->entries.emplace_back(k, v);
  }
  void memo_put(uint64_t idx) {
    memo_[idx] = top();
  }
  Value* memo_get(uint64_t idx) {
    auto it = memo_.find(idx);
    if (it == memo_.end()) fail("memo entry " + std::to_string(idx) + " is not defined");
    return it->second;
  }

  void step(uint8_t op) {
    switch (op) {
      case 0x80: {  // PROTO
        uint8_t v = *take(1);
        if (v > 5) fail("pickle protocol " + std::to_string(v) + " (expected 0..5)");
        proto_ = v;
        break;
      }
      case 0x95: length(le(8)); break;  // FRAME: only a read-ahead hint
      case '(': marks_.push_back(stack_.size()); break;
      case '0':
        if (stack_.size() > floor()) stack_.pop_back();
        else pop_mark();
        break;
      case '1': pop_mark(); break;
      case '2': push(top()); break;
      case 'N': push(make(Kind::None)); break;
      case 0x88: case 0x89: {
        Value* x = make(Kind::Bool);
        x->b = op == 0x88;
        push(x);
        break;
      }
      case 'I': {
        std::string s = line();
        if (s == "00" || s == "01") {
          Value* x = make(Kind::Bool);
          x->b = s == "01";
          push(x);
        } else {
          push(integer(parse_int(s)));
        }
        break;
      }
      case 'J': push(integer(static_cast<int32_t>(le(4)))); break;
      case 'K': push(integer(static_cast<int64_t>(le(1)))); break;
      case 'M': push(integer(static_cast<int64_t>(le(2)))); break;
      case 'L': push(integer(parse_int(line()))); break;
      case 0x8a: { size_t k = length(le(1)); push(integer(long_bytes(k))); break; }
      case 0x8b: {
        int64_t k = static_cast<int32_t>(le(4));
        if (k < 0) fail("negative LONG4 length");
        push(integer(long_bytes(length(static_cast<uint64_t>(k)))));
        break;
      }
      case 'F': {
        std::string s = line();
        Value* x = make(Kind::Float);
        try { x->f = std::stod(s); } catch (const std::exception&) { fail("bad float literal '" + s + "'"); }
        push(x);
        break;
      }
      case 'G': {
        const uint8_t* p = take(8);
        uint64_t bits = 0;
        for (int j = 0; j < 8; ++j) bits = (bits << 8) | p[j];
        Value* x = make(Kind::Float);
        x->f = std::bit_cast<double>(bits);
        push(x);
        break;
      }
      case 'S': push(str(unrepr(line()), true)); break;
      case 'T': {
        int64_t k = static_cast<int32_t>(le(4));
        if (k < 0) fail("negative BINSTRING length");
        size_t n = length(static_cast<uint64_t>(k));
        push(str(std::string(reinterpret_cast<const char*>(take(n)), n), true));
        break;
      }
      case 'U': { size_t n = length(le(1)); push(str(std::string(reinterpret_cast<const char*>(take(n)), n), true)); break; }
      case 'V': push(str(raw_unicode(line()), false)); break;
      case 'X': case 0x8c: case 0x8d: {
        size_t n = length(le(op == 'X' ? 4 : op == 0x8c ? 1 : 8));
        push(str(std::string(reinterpret_cast<const char*>(take(n)), n), false));
        break;
      }
      case 'B': case 'C': case 0x8e: case 0x96: {
        size_t n = length(le(op == 'B' ? 4 : op == 'C' ? 1 : 8));
        Value* x = make(Kind::Bytes);
        x->s.assign(reinterpret_cast<const char*>(take(n)), n);
        push(x);
        break;
      }
      case 0x97: case 0x98: fail("out-of-band buffers (pickle protocol 5 NEXT_BUFFER) are not supported");
      case ')': push(make(Kind::Tuple)); break;
      case 't': push(tuple(pop_mark())); break;
      case 0x85: { Value* a = pop(); push(tuple({a})); break; }
      case 0x86: { Value* b = pop(); Value* a = pop(); push(tuple({a, b})); break; }
      case 0x87: { Value* c = pop(); Value* b = pop(); Value* a = pop(); push(tuple({a, b, c})); break; }
      case ']': push(make(Kind::List)); break;
      case 'l': { Value* l = make(Kind::List); auto xs = pop_mark(); l->items.assign(xs.begin(), xs.end()); push(l); break; }
      case 'a': {
        Value* v = pop();
        Value* l = top();
        if (l->kind != Kind::List && l->kind != Kind::Object) fail("APPEND to a " + l->describe());
        l->items.push_back(v);
        break;
      }
      case 'e': {
        auto xs = pop_mark();
        Value* l = top();
        if (l->kind != Kind::List && l->kind != Kind::Object) fail("APPENDS to a " + l->describe());
        l->items.insert(l->items.end(), xs.begin(), xs.end());
        break;
      }
      case '}': push(make(Kind::Dict)); break;
      case 'd': {
        auto xs = pop_mark();
        if (xs.size() % 2) fail("DICT with an odd number of items");
        Value* dct = make(Kind::Dict);
        for (size_t j = 0; j < xs.size(); j += 2) dct->entries.emplace_back(xs[j], xs[j + 1]);
        push(dct);
        break;
      }
      case 's': { Value* v = pop(); Value* k = pop(); set_item(top(), k, v); break; }
      case 'u': {
        auto xs = pop_mark();
        if (xs.size() % 2) fail("SETITEMS with an odd number of items");
        Value* target = top();
        for (size_t j = 0; j < xs.size(); j += 2) set_item(target, xs[j], xs[j + 1]);
        break;
      }
      case 0x8f: push(make(Kind::Set)); break;
      case 0x90: {
        auto xs = pop_mark();
        Value* st = top();
        if (st->kind != Kind::Set) fail("ADDITEMS to a " + st->describe());
        st->items.insert(st->items.end(), xs.begin(), xs.end());
        break;
      }
      case 0x91: { Value* st = make(Kind::Set); auto xs = pop_mark(); st->items.assign(xs.begin(), xs.end()); push(st); break; }
      case 'p': memo_put(static_cast<uint64_t>(parse_int(line()))); break;
      case 'q': memo_put(le(1)); break;
      case 'r': memo_put(le(4)); break;
      case 0x94: memo_put(memo_.size()); break;
      case 'g': push(memo_get(static_cast<uint64_t>(parse_int(line())))); break;
      case 'h': push(memo_get(le(1))); break;
      case 'j': push(memo_get(le(4))); break;
      case 'c': {
        std::string module = line();
        std::string name = line();
        push(global(module, name));
        break;
      }
      case 0x93: {
        Value* name = pop();
        Value* module = pop();
        if (!name->is_str() || !module->is_str()) fail("STACK_GLOBAL needs two strings");
        push(global(module->text(), name->text()));
        break;
      }
      case 0x82: case 0x83: case 0x84: fail("extension-registry globals (EXT opcodes) are not supported");
      case 'R': { Value* args = pop(); Value* f = pop(); push(object(f, args, "REDUCE")); break; }
      case 0x81: { Value* args = pop(); Value* cls = pop(); push(object(cls, args, "NEWOBJ")); break; }
      case 0x92: {
        Value* kw = pop();
        Value* args = pop();
        Value* cls = pop();
        Value* o = object(cls, args, "NEWOBJ_EX");
        if (kw->kind != Kind::Dict) fail("NEWOBJ_EX keyword arguments are not a dict");
        o->kwargs = kw;
        push(o);
        break;
      }
      case 'i': {
        std::string module = line();
        std::string name = line();
        Value* cls = global(module, name);
        push(object(cls, tuple(pop_mark()), "INST"));
        break;
      }
      case 'o': {
        auto xs = pop_mark();
        if (xs.empty()) fail("OBJ without a class");
        Value* cls = xs.front();
        xs.erase(xs.begin());
        push(object(cls, tuple(xs), "OBJ"));
        break;
      }
      case 'b': {
        Value* state = pop();
        Value* o = top();
        if (o->kind != Kind::Object) fail("BUILD on a " + o->describe());
        o->state = state;
        break;
      }
      case 'P': case 'Q': {
        if (!policy_.allow_persistent_ids) fail("persistent ids are not expected in this file");
        Value* id = op == 'P' ? str(line(), false) : pop();
        Value* x = make(Kind::PersistentId);
        x->args = id;
        push(x);
        break;
      }
      default: {
        char buf[8];
        std::snprintf(buf, sizeof buf, "0x%02x", op);
        fail(std::string("unknown pickle opcode ") + buf);
      }
    }
  }

  const uint8_t* d_;
  size_t n_, pos_ = 0, op_pos_ = 0, count_ = 0;
  int proto_ = 0;
  const Policy& policy_;
  std::string where_;
  std::function<Value*(Kind)> make_;
  std::vector<Value*> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Value*> memo_;
};

// The tree must be finite (no cycles) and shallow enough for recursive readers.
void check_shape(const Value* root, size_t max_depth, const std::string& where) {
  enum : uint8_t { kOpen = 1, kDone = 2 };
  std::unordered_map<const Value*, uint8_t> seen;
  struct Frame { const Value* v; size_t next; };
  std::vector<Frame> st;
  auto children = [](const Value* v, size_t k) -> const Value* {
    size_t n = v->items.size();
    if (k < n) return v->items[k];
    k -= n;
    if (k < 2 * v->entries.size()) return k % 2 ? v->entries[k / 2].second : v->entries[k / 2].first;
    k -= 2 * v->entries.size();
    const Value* extra[3] = {v->args, v->kwargs, v->state};
    for (const Value* e : extra) {
      if (!e) continue;
      if (k == 0) return e;
      --k;
    }
    return reinterpret_cast<const Value*>(1);  // end marker
  };
  const Value* kEnd = reinterpret_cast<const Value*>(1);
  st.push_back({root, 0});
  seen[root] = kOpen;
  while (!st.empty()) {
    Frame& f = st.back();
    const Value* c = children(f.v, f.next++);
    if (c == kEnd) {
      seen[f.v] = kDone;
      st.pop_back();
      continue;
    }
    auto [it, fresh] = seen.emplace(c, kOpen);
    if (!fresh) {
      if (it->second == kOpen) throw InputError(where + ": the pickle holds a recursive structure");
      continue;
    }
    if (st.size() >= max_depth)
      throw InputError(where + ": the pickle nests deeper than " + std::to_string(max_depth) + " levels");
    st.push_back({c, 0});
  }
}

}  // namespace

Tree unpickle(const uint8_t* data, size_t size, const Policy& policy, const std::string& where) {
  Tree t;
  Machine m(data, size, policy, where, [&t](Kind k) { return t.make(k); });
  const Value* root = m.run();
  check_shape(root, policy.limits.max_depth, where);
  t.root_ = root;
  return t;
}

}  // namespace haptic::pickle
