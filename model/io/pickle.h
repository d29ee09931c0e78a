#pragma once
// A restricted unpickler: it reads Python pickles (protocols 0-5, including Python 2 pickles,
// whose byte strings it keeps as latin-1 text) into an inert tree of values and never executes
// anything. Globals resolve only through the caller's allow-list; calling an allowed global
// (REDUCE, NEWOBJ, INST/OBJ) and BUILD produce placeholder objects that merely hold their
// arguments and state as data. Any global not allowed refuses the whole file, naming it.
// Cycles, excessive nesting and undefined memo entries are errors too.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace haptic::pickle {

enum class Kind {
  None, Bool, Int, Float, Str, Bytes,
  Tuple, List, Dict, Set,  // Set also holds frozensets
  Global,                  // a reference to module.name, never resolved to code
  Object,                  // an allowed global applied to arguments, plus any BUILD state
  PersistentId             // an out-of-band reference (torch storages), interpreted by the caller
};

const char* kind_name(Kind k);

struct Value {
  Kind kind = Kind::None;
  bool b = false;
  int64_t i = 0;
  double f = 0;
  // Str: UTF-8 text; or, with latin1 set, the raw bytes of a Python 2 string (each byte one
  // latin-1 character, as Python's encoding='latin1' reads it). Bytes: raw bytes.
  // Global: "module.name"; Object: its class or callable, "module.name".
  std::string s;
  bool latin1 = false;
  std::vector<const Value*> items;                              // Tuple/List/Set; Object's APPENDS
  std::vector<std::pair<const Value*, const Value*>> entries;   // Dict; Object's SETITEMS
  const Value* args = nullptr;    // Object: the argument tuple; PersistentId: the id
  const Value* kwargs = nullptr;  // Object from NEWOBJ_EX
  const Value* state = nullptr;   // Object: what BUILD gave it

  bool is_str() const { return kind == Kind::Str; }
  // Str as UTF-8 (latin-1 strings converted); throws std::logic_error for other kinds.
  std::string text() const;
  bool is_dict_like() const { return kind == Kind::Dict || kind == Kind::Object; }
  // The entry whose key is the string `key`, in a Dict or an Object's items; nullptr if absent.
  const Value* get(const std::string& key) const;
  // "dict", "tuple of 3", "object collections.OrderedDict", ... for messages.
  std::string describe() const;
};

struct Limits {
  size_t max_depth = 256;          // nesting of containers in the final tree
  size_t max_values = 50'000'000;  // values created
  size_t max_input = size_t{1} << 31;
};

struct Policy {
  // Whether module.name may appear. Names in protocol 0-2 pickles arrive mapped to Python 3
  // names as Python's fix_imports does (__builtin__ -> builtins, copy_reg -> copyreg,
  // commands.Popen -> subprocess.Popen, ...).
  std::function<bool(const std::string& module, const std::string& name)> allow;
  bool allow_persistent_ids = false;
  // Appended to the refusal message (e.g. how to allow a global on the command line).
  std::string refusal_hint;
  Limits limits;
};

// The values live in the tree, which owns them all (so cycles cannot leak and deep structures
// free without recursion).
class Tree {
 public:
  const Value* root() const { return root_; }
  size_t size() const { return arena_.size(); }

 private:
  friend Tree unpickle(const uint8_t*, size_t, const Policy&, const std::string&);
  Value* make(Kind k);
  std::vector<std::unique_ptr<Value>> arena_;
  const Value* root_ = nullptr;
};

// Errors are InputError("<where>: ..."), naming the opcode offset or the refused global.
Tree unpickle(const uint8_t* data, size_t size, const Policy& policy, const std::string& where);

}  // namespace haptic::pickle
