//! Which functions of a firmware image can run when a given function is called: a call
//! graph built from `llvm-objdump -d -C --no-show-raw-insn` output (Thumb-2).
//!
//! `reach DISASSEMBLY ROOT`: lists nothing on success; prints every reachable
//! double-precision soft-float routine and every reachable panic path with the chain of
//! calls that leads to it, and every indirect branch (which a static graph cannot follow),
//! and then exits non-zero. The last line is a summary the test script prints.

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

/// The symbol of `<name+0x10>`, without the offset.
fn target(operands: &str) -> Option<&str> {
    let start = operands.rfind('<')? + 1;
    let end = start + operands.get(start..)?.find('>')?;
    let sym = operands.get(start..end)?;
    Some(sym.rsplit_once("+0x").map_or(sym, |(s, _)| s))
}

fn parse(text: &str) -> BTreeMap<String, Func> {
    let mut funcs: BTreeMap<String, Func> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some(head) = trimmed.strip_suffix(">:") {
            // `00000400 <name>:`
            current = head.split_once(" <").map(|(_, name)| name.to_string());
            if let Some(name) = &current {
                funcs.entry(name.clone()).or_default();
            }
            continue;
        }
        let (Some(name), Some((addr, insn))) = (&current, trimmed.split_once(':')) else { continue };
        if addr.is_empty() || !addr.chars().all(|c| c.is_ascii_hexdigit()) {
            continue;
        }
        let insn = insn.trim();
        let (mnemonic, operands) = insn.split_once(char::is_whitespace).unwrap_or((insn, ""));
        let operands = operands.trim();
        let f = funcs.entry(name.clone()).or_default();
        if is_branch(mnemonic) {
            if let Some(t) = target(operands) {
                if t != name {
                    f.callees.insert(t.to_string());
                }
                continue;
            }
        }
        let through_register = (mnemonic.starts_with("bx") && operands != "lr")
            || (mnemonic.starts_with("blx") && !operands.contains('<'))
            || ((mnemonic.starts_with("mov") || mnemonic.starts_with("ldr"))
                && operands.split(',').next().is_some_and(|r| r.trim() == "pc"));
        if through_register {
            f.indirect.push(format!("{addr}: {insn}"));
        }
    }
    funcs
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(root)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: reach DISASSEMBLY ROOT");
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
    let chain = |mut f: &str| {
        let mut v = vec![f];
        while let Some(p) = parent.get(f) {
            v.push(p);
            f = p;
        }
        v.reverse();
        v.join(" -> ")
    };

    let mut bad = 0usize;
    for f in &seen {
        if is_f64_routine(f) {
            println!("f64 soft-float routine reachable: {}", chain(f));
            bad += 1;
        }
        if is_panic(f) {
            println!("panic path reachable: {}", chain(f));
            bad += 1;
        }
        for i in funcs.get(*f).map(|x| &x.indirect).into_iter().flatten() {
            println!("indirect branch in {f} (not followed): {i}");
            bad += 1;
        }
        if !funcs.contains_key(*f) {
            println!("branch target {f} is not a function of the image: {}", chain(f));
            bad += 1;
        }
    }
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
