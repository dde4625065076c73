"""The fuzzer's decoding is order-defined (issue 16): tests/fuzz/fuzz_api.c never reads
the input twice in one full expression -- the arguments of one call or the operands of
one operator -- because C leaves their order unspecified and gcc (the corpus replay) and
clang (libFuzzer) then decode the same bytes into different calls. This test scans the
harness's statements for two reads in one (declarations with several initialisers and
the arms of ?: are sequenced, so they are allowed); `make fuzz-order` (run by make fuzz)
compares the call traces of both compilers on the corpus. Reference: C99 6.5 p3 and
6.5.2.2 p10 (the order of evaluation of operands and arguments is unspecified)."""
import os
import re

from conftest import ROOT

READS = r"\b(u8|u16|u32|u64|fz_real|fz_vec|pick_id)\s*\("


def _statements(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    text = re.sub(r"#[^\n]*", "", text)
    return [" ".join(s.split()) for s in re.split(r"[;{}]", text)]


def _sequenced(stmt):
    """True if every read of stmt is its own full expression or a sequenced part."""
    if len(re.findall(READS, stmt)) < 2:
        return True
    # `T a = f(in), b = f(in)`: each init-declarator is a full expression
    m = re.match(r"^(const\s+)?(static\s+)?[\w\s\*]+?\s+\**\w+\s*=", stmt)
    if m:
        parts, depth, cur = [], 0, ""
        for ch in stmt:
            depth += ch in "([" and 1 or (ch in ")]" and -1 or 0)
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
            else:
                cur += ch
        parts.append(cur)
        if len(parts) > 1:
            return all(_sequenced(p) for p in parts)
    # c ? f(in) : g(in): the condition, then one arm
    if "?" in stmt and ":" in stmt:
        cond, rest = stmt.split("?", 1)
        arms = rest.rsplit(":", 1)
        return (len(re.findall(READS, cond)) <= 1 and all(len(re.findall(READS, a)) <= 1
                                                        or _sequenced(a) for a in arms))
    return False


def test_fuzzer_reads_its_input_in_a_defined_order():
    path = os.path.join(ROOT, "tests", "fuzz", "fuzz_api.c")
    text = open(path, encoding="utf-8").read()
    # the readers themselves combine reads through statements of their own
    bad = [s for s in _statements(text) if not _sequenced(s)
           and not s.startswith(("static uint32_t u", "static uint64_t u", "return a |"))]
    assert not bad, "reads in an unspecified order in fuzz_api.c: %s" % bad[:5]


def test_the_check_finds_the_old_mistake():
    assert not _sequenced("return ps_springs_set(s, u8(in), fz_real(in), fz_real(in), "
                          "fz_real(in))")
    assert not _sequenced("st = ps_world_add_column(w, names[u8(&in) % 6], "
                          "sizes[u8(&in) % 6], &idx)")
    assert _sequenced("ps_real a = fz_real(in), b = fz_real(in)")
    assert _sequenced("size_t cap = how == 0 ? (size_t)u8(&in) * 4 : big[u8(&in) % 3]")
