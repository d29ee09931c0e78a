// The restricted unpickler: every protocol Python writes (0-5, checked against pickles made by
// Debian's python3 when present), Python 2 strings, inert objects, and the refusals: globals
// off the allow-list, undefined memo entries, truncation, cycles, nesting, size limits.
#include "model/io/array.h"
#include "model/io/pickle.h"
#include "tests/testutil.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace haptic;
using namespace haptic::pickle;

namespace {

std::vector<uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }

// A literal with embedded NULs, whole.
#define P(lit) std::string(lit, sizeof(lit) - 1)

std::string hex(const char* h) {
  std::string out;
  for (size_t i = 0; h[i] && h[i + 1]; i += 2) out += static_cast<char>(std::stoi(std::string(h + i, 2), nullptr, 16));
  return out;
}

Policy allow(std::initializer_list<const char*> names) {
  std::set<std::string> ok(names.begin(), names.end());
  Policy p;
  p.allow = [ok](const std::string& m, const std::string& n) { return ok.count(m + "." + n) != 0; };
  return p;
}

Tree load(const std::string& s, const Policy& p = allow({})) {
  auto b = bytes(s);
  return unpickle(b.data(), b.size(), p, "t.pkl");
}

std::string error_of(const std::string& s, const Policy& p = allow({})) {
  try {
    load(s, p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no InputError>";
}

// A canonical text form, written identically by the Python side of the round-trip test.
std::string canon(const Value* v) {
  char buf[64];
  switch (v->kind) {
    case Kind::None: return "N";
    case Kind::Bool: return v->b ? "T" : "F";
    case Kind::Int: return "i" + std::to_string(v->i);
    case Kind::Float: std::snprintf(buf, sizeof buf, "f%.17g", v->f); return buf;
    case Kind::Str:
    case Kind::Bytes: {
      std::string t = v->kind == Kind::Str ? v->text() : v->s, out = v->kind == Kind::Str ? "s" : "b";
      for (unsigned char c : t) { std::snprintf(buf, sizeof buf, "%02x", c); out += buf; }
      return out;
    }
    case Kind::Tuple: case Kind::List: case Kind::Set: {
      std::string out = v->kind == Kind::Tuple ? "(" : v->kind == Kind::List ? "[" : "{";
      for (const Value* x : v->items) out += canon(x) + ",";
      return out + (v->kind == Kind::Tuple ? ")" : v->kind == Kind::List ? "]" : "}");
    }
    case Kind::Dict: {
      std::string out = "<";
      for (const auto& [k, x] : v->entries) out += canon(k) + ":" + canon(x) + ",";
      return out + ">";
    }
    default: return "?";
  }
}

}  // namespace

TEST(Pickle, Protocol2Basics) {
  // {'a': 1, 'b': [True, None, 2.5], 'c': (-3, 'x')} as Python 3 writes it with protocol 2.
  const std::string p = hex(
      "80027d71002858010000006171014b0158010000006271025d710328884e4740040000000000006558010000"
      "006371044afdffffff5801000000787105867106752e");
  Tree t = load(p);
  const Value* r = t.root();
  ASSERT_EQ(r->kind, Kind::Dict);
  EXPECT_EQ(r->get("a")->i, 1);
  const Value* b = r->get("b");
  ASSERT_EQ(b->kind, Kind::List);
  ASSERT_EQ(b->items.size(), 3u);
  EXPECT_TRUE(b->items[0]->b);
  EXPECT_EQ(b->items[1]->kind, Kind::None);
  EXPECT_EQ(b->items[2]->f, 2.5);
  const Value* c = r->get("c");
  ASSERT_EQ(c->kind, Kind::Tuple);
  EXPECT_EQ(c->items[0]->i, -3);
  EXPECT_EQ(c->items[1]->text(), "x");
  EXPECT_EQ(r->get("zz"), nullptr);
}

TEST(Pickle, Python2StringsAreLatin1) {
  // SHORT_BINSTRING 'caf\xe9' (a Python 2 str).
  Tree t = load(hex("80025504636166e971002e"));
  ASSERT_EQ(t.root()->kind, Kind::Str);
  EXPECT_TRUE(t.root()->latin1);
  EXPECT_EQ(t.root()->s, std::string("caf\xe9"));
  EXPECT_EQ(t.root()->text(), "caf\u00e9");
  // Protocol 0 STRING with escapes, and UNICODE raw-unicode-escape.
  EXPECT_EQ(load("S'a\\nb\\x41\\''\np0\n.").root()->text(), "a\nbA'");
  EXPECT_EQ(load("V\\u00e9t\\u00e9\np0\n.").root()->text(), "\u00e9t\u00e9");
}

TEST(Pickle, AllowedGlobalsBecomeInertObjects) {
  // collections.OrderedDict() with items and a BUILD state; a REDUCE of an allowed function.
  const std::string p = hex(
      "800263636f6c6c656374696f6e730a4f726465726564446963740a71002952710158010000006b71024b0773"
      "7d710358040000006d65746171044b0173622e");
  Tree t = load(p, allow({"collections.OrderedDict"}));
  const Value* o = t.root();
  ASSERT_EQ(o->kind, Kind::Object);
  EXPECT_EQ(o->s, "collections.OrderedDict");
  EXPECT_EQ(o->args->kind, Kind::Tuple);
  EXPECT_EQ(o->get("k")->i, 7);
  ASSERT_NE(o->state, nullptr);
  EXPECT_EQ(o->state->get("meta")->i, 1);
  // INST (protocol 0) with its arguments, and a global passed as data.
  Tree inst = load("(S'x'\nicollections\nOrderedDict\np0\n.", allow({"collections.OrderedDict"}));
  EXPECT_EQ(inst.root()->s, "collections.OrderedDict");
  EXPECT_EQ(inst.root()->args->items.at(0)->text(), "x");
  Tree g = load(P("\x80\x02""ctorch\nFloatStorage\nq\x00."), allow({"torch.FloatStorage"}));
  EXPECT_EQ(g.root()->kind, Kind::Global);
  EXPECT_EQ(g.root()->s, "torch.FloatStorage");
}

TEST(Pickle, RefusesGlobalsOffTheAllowList) {
  std::string e = error_of(P("\x80\x02""cos\nsystem\nq\x00X\x02\x00\x00\x00lsq\x01\x85R."));
  EXPECT_NE(e.find("refused global 'os.system'"), std::string::npos) << e;
  EXPECT_NE(e.find("t.pkl"), std::string::npos) << e;
  // Python 3 writes subprocess.Popen as commands.Popen at protocol 2; the message says Popen's
  // real name, and at protocol 4 no renaming happens.
  EXPECT_NE(error_of("\x80\x02""ccommands\nPopen\n.").find("'subprocess.Popen'"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02""c__builtin__\neval\n.").find("'builtins.eval'"), std::string::npos);
  EXPECT_NE(error_of(P("\x80\x04\x8c\x08""builtins\x8c\x04""eval\x93."))
                .find("'builtins.eval'"),
            std::string::npos);
  Policy p = allow({});
  p.refusal_hint = "use --allow-global";
  EXPECT_NE(error_of("cos\nsystem\n.", p).find("use --allow-global"), std::string::npos);
  // Calling something that is not a global, or persistent ids where none are expected.
  EXPECT_NE(error_of("\x80\x02K\x01)R.").find("REDUCE applies a int"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02K\x01Q.").find("persistent ids"), std::string::npos);
  EXPECT_NE(error_of(std::string("\x80\x02\x82\x01.", 5)).find("EXT"), std::string::npos);
}

TEST(Pickle, MalformedInputIsRefused) {
  EXPECT_NE(error_of("\x80\x02h\x05.").find("memo entry 5 is not defined"), std::string::npos);
  EXPECT_NE(error_of(std::string("\x80\x02X\x10\x00\x00\x00""abc", 10)).find("runs past the end"),
            std::string::npos);
  EXPECT_NE(error_of("\x80\x02K").find("truncated"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02N").find("without STOP"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02\xff.").find("unknown pickle opcode 0xff"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02""a.").find("stack underflow"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02NN.").find("STOP with 2 values"), std::string::npos);
  EXPECT_NE(error_of("\x80\x09N.").find("protocol 9"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02K\x01K\x02K\x03s.").find("SETITEM on a int"), std::string::npos);
  EXPECT_NE(error_of("\x80\x02]e.").find("no MARK"), std::string::npos);
  EXPECT_NE(error_of("I12x\n.").find("bad integer literal"), std::string::npos);
  // A 9-byte LONG1 that does not fit 64 bits.
  EXPECT_NE(error_of(std::string("\x80\x02\x8a\x09\x00\x00\x00\x00\x00\x00\x00\x00\x01.", 14))
                .find("does not fit 64 bits"),
            std::string::npos);
  EXPECT_EQ(load(std::string("\x80\x02\x8a\x09\xff\xff\xff\xff\xff\xff\xff\xff\xff.", 14)).root()->i, -1);
}

TEST(Pickle, CyclesDepthAndSizeAreBounded) {
  // l = []; l.append(l)
  EXPECT_NE(error_of(hex("80025d71006800612e")).find("recursive structure"), std::string::npos);
  std::string deep = "\x80\x02";
  for (int i = 0; i < 300; ++i) deep += "]";
  for (int i = 0; i < 299; ++i) deep += "a";
  deep += ".";
  EXPECT_NE(error_of(deep).find("nests deeper than 256"), std::string::npos);
  Policy p = allow({});
  p.limits.max_depth = 1000;
  EXPECT_EQ(load(deep, p).root()->items.size(), 1u);
  p.limits.max_values = 100;
  EXPECT_NE(error_of(deep, p).find("more than 100 values"), std::string::npos);
  // Shared (not cyclic) references are fine: [x, x].
  Tree t = load(hex("80025d285d71016801652e"));
  EXPECT_EQ(t.root()->items.at(0), t.root()->items.at(1));
}

TEST(Pickle, EveryProtocolMatchesPython) {
  if (std::system("/usr/bin/python3 -c 'import pickle' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "/usr/bin/python3 not available";
  fs::path d = fs::temp_directory_path() / ("haptic_test_pickle_" + std::to_string(::getpid()));
  fs::create_directories(d);
  const std::string script = R"PY(
import pickle, sys
shared = [1, 2]
obj = {'ints': [0, 1, -1, 255, 256, 65535, 65536, -2**31, 2**31, 2**40, -2**63, 2**63 - 1],
       'floats': (0.5, -1e300, 3.141592653589793), 'text': 'h\u00e9llo \u4e2d', 'bytes': b'\x00\xff',
       'none': None, 'bools': [True, False], 'nested': {'a': [[], ()], 'b': {1: 2}},
       'shared': [shared, shared], 'long': 'x' * 300, 'set': {7}, 'fs': frozenset([8]),
       'tuples': [(1,), (1, 2), (1, 2, 3), (1, 2, 3, 4)], 'blong': b'y' * 300}
def canon(v):
    if v is None: return 'N'
    if v is True: return 'T'
    if v is False: return 'F'
    if isinstance(v, int): return 'i%d' % v
    if isinstance(v, float): return 'f%.17g' % v
    if isinstance(v, str): return 's' + v.encode().hex()
    if isinstance(v, bytes): return 'b' + v.hex()
    if isinstance(v, tuple): return '(' + ''.join(canon(x) + ',' for x in v) + ')'
    if isinstance(v, list): return '[' + ''.join(canon(x) + ',' for x in v) + ']'
    if isinstance(v, (set, frozenset)): return '{' + ''.join(canon(x) + ',' for x in v) + '}'
    if isinstance(v, dict): return '<' + ''.join(canon(k) + ':' + canon(x) + ',' for k, x in v.items()) + '>'
for proto in range(6):
    o = dict(obj)
    if proto < 4:  # below protocol 4 sets are builtins.set(...) calls, i.e. globals
        o.pop('set'); o.pop('fs')
    if proto < 3:  # and bytes are _codecs.encode(...) calls
        o.pop('bytes'); o.pop('blong')
    open(sys.argv[1] + '/p%d.pkl' % proto, 'wb').write(pickle.dumps(o, protocol=proto))
    open(sys.argv[1] + '/p%d.txt' % proto, 'w').write(canon(o))
)PY";
  std::ofstream(d / "gen.py") << script;
  ASSERT_EQ(std::system(("/usr/bin/python3 " + (d / "gen.py").string() + " " + d.string()).c_str()), 0);
  for (int proto = 0; proto <= 5; ++proto) {
    SCOPED_TRACE("protocol " + std::to_string(proto));
    std::ifstream f(d / ("p" + std::to_string(proto) + ".pkl"), std::ios::binary);
    std::vector<uint8_t> b{std::istreambuf_iterator<char>(f), {}};
    std::ifstream txt(d / ("p" + std::to_string(proto) + ".txt"));
    std::string want{std::istreambuf_iterator<char>(txt), {}};
    Tree t = unpickle(b.data(), b.size(), allow({}), "p.pkl");
    EXPECT_EQ(canon(t.root()), want);
  }
  fs::remove_all(d);
}
