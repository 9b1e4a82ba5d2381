//! Which functions of a firmware image can run when a given function is called: a call
//! graph built from `llvm-objdump -d --no-show-raw-insn` output (Thumb-2, not demangled:
//! `-C` would put `<` and `>` into names; legacy symbols are demangled for the messages).
//!
//! `reach [--allow-f64] DISASSEMBLY ROOT` lists the functions reachable from `ROOT`, then
//! every reachable double-precision soft-float routine (unless `--allow-f64`: the f64
//! image) and every reachable panic path, each with the chain of calls that leads to it,
//! and every indirect branch (a static call graph cannot follow one, so it counts as a
//! problem too). Exits non-zero if there is any problem. The last line is a summary.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::fs;
use std::process::ExitCode;

#[derive(Default)]
struct Func {
    /// Direct branch targets outside the function (calls and tail calls).
    callees: BTreeSet<String>,
    /// Instructions that branch through a register other than `lr`.
    indirect: Vec<String>,
}

/// True for a symbol of the double-precision soft-float runtime (compiler-builtins and
/// libgcc names): `__aeabi_dadd`, `__aeabi_f2d`, `__adddf3`, `__extendsfdf2`,
/// `__truncdfsf2`, `__floatsidf`, `__fixdfsi`, `__ledf2`, ...
fn is_f64_routine(name: &str) -> bool {
    if let Some(rest) = name.strip_prefix("__aeabi_") {
        return rest.starts_with('d') || rest.ends_with("2d");
    }
    name.starts_with("__") && name.contains("df")
}

/// True for the panic machinery: the handler (`rust_begin_unwind`, or the firmware's
/// `panic` function) and everything in `core::panicking`.
fn is_panic(name: &str) -> bool {
    name == "rust_begin_unwind" || name.contains("panic")
}

fn is_branch(mnemonic: &str) -> bool {
    let m = mnemonic.trim_end_matches(".w").trim_end_matches(".n");
    const CONDS: [&str; 17] =
        ["eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al"];
    matches!(m, "b" | "bl" | "blx" | "cbz" | "cbnz") || m.strip_prefix('b').is_some_and(|c| CONDS.contains(&c))
}

/// The branch target address: the `0x...` operand before `<symbol+offset>`.
fn target(operands: &str) -> Option<u64> {
    let before = operands.get(..operands.find('<')?)?;
    let hex = before.split([' ', ',']).rev().find(|t| t.starts_with("0x"))?;
    u64::from_str_radix(hex.trim_start_matches("0x"), 16).ok()
}

/// One decoded instruction: its function, address and text.
struct Insn<'a> {
    func: &'a str,
    addr: &'a str,
    mnemonic: &'a str,
    operands: &'a str,
}

/// Functions by start address, and the instructions of each.
fn parse(text: &str) -> BTreeMap<String, Func> {
    // Pass 1: function symbols. Mapping symbols (`$t`, `$d`: code resumes after a literal
    // pool, data in code) do not start functions.
    let mut starts: BTreeMap<u64, &str> = BTreeMap::new();
    let mut insns = Vec::new();
    let mut current: Option<&str> = None;
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some(head) = trimmed.strip_suffix(">:") {
            // `00000400 <name>:`
            if let Some((addr, name)) = head.split_once(" <") {
                if !name.starts_with('$') {
                    if let Ok(a) = u64::from_str_radix(addr, 16) {
                        starts.insert(a, name);
                        current = Some(name);
                    }
                }
            }
            continue;
        }
        let (Some(func), Some((addr, insn))) = (current, trimmed.split_once(':')) else { continue };
        if addr.is_empty() || !addr.chars().all(|c| c.is_ascii_hexdigit()) {
            continue;
        }
        let insn = insn.trim();
        let (mnemonic, operands) = insn.split_once(char::is_whitespace).unwrap_or((insn, ""));
        insns.push(Insn { func, addr, mnemonic, operands: operands.trim() });
    }
    let owner = |a: u64| starts.range(..=a).next_back().map(|(_, f)| *f);

    // Pass 2: edges.
    let mut funcs: BTreeMap<String, Func> = starts.values().map(|f| (f.to_string(), Func::default())).collect();
    for i in insns {
        let Some(f) = funcs.get_mut(i.func) else { continue };
        if is_branch(i.mnemonic) {
            if let Some(t) = target(i.operands).and_then(owner) {
                if t != i.func {
                    f.callees.insert(t.to_string());
                }
                continue;
            }
        }
        let through_register = (i.mnemonic.starts_with("bx") && i.operands != "lr")
            || (i.mnemonic.starts_with("blx") && !i.operands.contains('<'))
            || ((i.mnemonic.starts_with("mov") || i.mnemonic.starts_with("ldr"))
                && i.operands.split(',').next().is_some_and(|r| r.trim() == "pc"));
        if through_register {
            f.indirect.push(format!("{}: {} {}", i.addr, i.mnemonic, i.operands));
        }
    }
    funcs
}

/// A readable form of a legacy-mangled Rust symbol (`_ZN...E`, hash dropped); other
/// symbols as they are.
fn demangle(sym: &str) -> String {
    let Some(mut rest) = sym.strip_prefix("_ZN") else { return sym.to_string() };
    let mut parts = Vec::new();
    while let Some(len_end) = rest.find(|c: char| !c.is_ascii_digit()).filter(|&e| e > 0) {
        let Ok(len) = rest[..len_end].parse::<usize>() else { break };
        let Some(part) = rest.get(len_end..len_end + len) else { break };
        parts.push(part);
        rest = &rest[len_end + len..];
    }
    if parts.last().is_some_and(|h| h.len() == 17 && h.starts_with('h')) {
        parts.pop();
    }
    let mut out = parts.join("::");
    for (from, to) in
        [("$LT$", "<"), ("$GT$", ">"), ("$u20$", " "), ("$C$", ","), ("$RF$", "&"), ("$BP$", "*"), ("..", "::")]
    {
        out = out.replace(from, to);
    }
    out
}

/// `root -> ... -> f` along the breadth-first parents.
fn call_chain(parent: &BTreeMap<&str, &str>, f: &str) -> String {
    let mut v = vec![demangle(f)];
    let mut at = f;
    while let Some(p) = parent.get(at) {
        v.push(demangle(p));
        at = p;
    }
    v.reverse();
    v.join(" -> ")
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let allow_f64 = args.first().is_some_and(|a| a == "--allow-f64");
    if allow_f64 {
        args.remove(0);
    }
    let (Some(path), Some(root)) = (args.first(), args.get(1)) else {
        eprintln!("usage: reach [--allow-f64] DISASSEMBLY ROOT");
        return ExitCode::FAILURE;
    };
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("reach: {path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let funcs = parse(&text);
    if !funcs.contains_key(root.as_str()) {
        eprintln!("reach: no function {root} in {path}");
        return ExitCode::FAILURE;
    }

    // Breadth-first from the root; `parent` gives the shortest call chain to each function.
    let mut parent: BTreeMap<&str, &str> = BTreeMap::new();
    let mut queue = VecDeque::from([root.as_str()]);
    let mut seen = BTreeSet::from([root.as_str()]);
    while let Some(f) = queue.pop_front() {
        for c in funcs.get(f).map(|x| &x.callees).into_iter().flatten() {
            if seen.insert(c.as_str()) {
                parent.insert(c.as_str(), f);
                queue.push_back(c.as_str());
            }
        }
    }
    let chain = |f: &str| call_chain(&parent, f);

    let mut bad = 0usize;
    for f in &seen {
        if is_f64_routine(f) && !allow_f64 {
            println!("f64 soft-float routine reachable: {}", chain(f));
            bad += 1;
        }
        if is_panic(f) {
            println!("panic path reachable: {}", chain(f));
            bad += 1;
        }
        for i in funcs.get(*f).map(|x| &x.indirect).into_iter().flatten() {
            println!("indirect branch in {} (not followed): {i}", demangle(f));
            bad += 1;
        }
        if !funcs.contains_key(*f) {
            println!("branch target {} is not a function of the image: {}", demangle(f), chain(f));
            bad += 1;
        }
    }
    let names: Vec<String> = seen.iter().map(|f| demangle(f)).collect();
    println!("reachable from {root}: {}", names.join(", "));
    let all_f64: Vec<&String> = funcs.keys().filter(|f| is_f64_routine(f)).collect();
    println!(
        "{root}: {} functions reachable, {bad} problems; f64 soft-float routines in the whole image: {}",
        seen.len(),
        if all_f64.is_empty() { "none".to_string() } else { format!("{all_f64:?}") }
    );
    if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
