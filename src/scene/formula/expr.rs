//! The formula language: a tokenizer and recursive-descent parser to an expression tree, exact
//! symbolic partial derivatives of that tree, and a compiled evaluator ([`Program`]) that
//! runs several formulas at once, sharing their common subexpressions, over a block of points.
//!
//! Grammar (`docs/scene.md`, "Formulas"), lowest precedence first:
//!
//! ```text
//! sum     = product { ("+" | "-") product }
//! product = unary { ("*" | "/") unary }
//! unary   = ("-" | "+") unary | power
//! power   = atom [ "^" unary ]             (right-associative: 2^3^2 = 2^9; -x^2 = -(x^2))
//! atom    = number | variable | "pi" | "e" | function "(" sum { "," sum } ")" | "(" sum ")"
//! ```
//!
//! Functions: `sin cos tan asin acos atan sqrt abs exp ln` (one argument), `pow min max` (two).
//! Every error carries the 1-based character position in the formula where it was found.
//!
//! Derivatives are exact: `d|a| = sign(a) a'`, `d min(a, b) = a' if a < b else b'`,
//! `d a^c = c a^(c-1) a'` for an exponent `c` without variables (no `ln a`, so `x^2` has a
//! derivative at `x < 0`), `d a^b = a^b (b' ln a + b a' / a)` otherwise. The tree is simplified
//! while it is built (constants folded, `0 * a`, `1 * a`, `a + 0` removed), so that a
//! derivative does not evaluate `0 * ln(a)` and turn a finite value into NaN.

use std::fmt;

/// The longest formula accepted, in characters: far beyond any surface's formula, and it
/// bounds the tree (and its derivatives) that the rest of the module builds.
pub const MAX_FORMULA_CHARS: usize = 2000;

/// The deepest nesting of operators and parentheses accepted.
const MAX_DEPTH: usize = 100;

/// The most nodes a derivative may have (a derivative grows with the square of the depth at
/// worst; this keeps every evaluation of every accepted formula cheap).
const MAX_NODES: usize = 200_000;

/// A formula that cannot be parsed or differentiated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("at character {position}: {message}")]
pub struct ExprError {
    /// 1-based character position in the formula.
    pub position: usize,
    /// What was wrong and what was expected.
    pub message: String,
}

/// A formula surface that cannot be built; `key` is relative to the surface's table
/// (`x`, `f`, `resolution`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct FormulaError {
    /// The key inside the surface's table.
    pub key: String,
    /// What is wrong and what was expected.
    pub message: String,
}

fn err<T>(position: usize, message: impl Into<String>) -> Result<T, ExprError> {
    Err(ExprError {
        position,
        message: message.into(),
    })
}

/// A binary operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Min,
    Max,
}

/// A function of one argument (`Sign` only appears in derivatives of `abs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fun {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sqrt,
    Abs,
    Exp,
    Ln,
    Sign,
}

impl Fun {
    fn apply(self, a: f64) -> f64 {
        match self {
            Fun::Sin => a.sin(),
            Fun::Cos => a.cos(),
            Fun::Tan => a.tan(),
            Fun::Asin => a.asin(),
            Fun::Acos => a.acos(),
            Fun::Atan => a.atan(),
            Fun::Sqrt => a.sqrt(),
            Fun::Abs => a.abs(),
            Fun::Exp => a.exp(),
            Fun::Ln => a.ln(),
            Fun::Sign => {
                if a > 0.0 {
                    1.0
                } else if a < 0.0 {
                    -1.0
                } else {
                    a // 0 stays 0, NaN stays NaN
                }
            }
        }
    }
}

impl Bin {
    fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Bin::Add => a + b,
            Bin::Sub => a - b,
            Bin::Mul => a * b,
            Bin::Div => a / b,
            Bin::Pow => pow(a, b),
            Bin::Min => a.min(b),
            Bin::Max => a.max(b),
        }
    }
}

/// `a^b`, with integer exponents by repeated multiplication (exact for `x^2` and faster).
fn pow(a: f64, b: f64) -> f64 {
    if b == b.trunc() && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

/// An expression tree. `pos` is the 1-based character where the operation was written.
#[derive(Clone, Debug, PartialEq)]
enum Node {
    Num(f64),
    Var(usize),
    Neg(Box<Node>),
    Bin(Bin, Box<Node>, Box<Node>, usize),
    Fun(Fun, Box<Node>, usize),
    /// `if a < b { then } else { otherwise }`: derivatives of `min` and `max`.
    IfLess(Box<[Node; 4]>),
}

impl Node {
    fn num(&self) -> Option<f64> {
        match self {
            Node::Num(v) => Some(*v),
            _ => None,
        }
    }

    fn has_vars(&self) -> bool {
        match self {
            Node::Num(_) => false,
            Node::Var(_) => true,
            Node::Neg(a) | Node::Fun(_, a, _) => a.has_vars(),
            Node::Bin(_, a, b, _) => a.has_vars() || b.has_vars(),
            Node::IfLess(n) => n.iter().any(Node::has_vars),
        }
    }

    fn count(&self) -> usize {
        1 + match self {
            Node::Num(_) | Node::Var(_) => 0,
            Node::Neg(a) | Node::Fun(_, a, _) => a.count(),
            Node::Bin(_, a, b, _) => a.count() + b.count(),
            Node::IfLess(n) => n.iter().map(Node::count).sum(),
        }
    }

    fn neg(a: Node) -> Node {
        match a {
            Node::Num(v) => Node::Num(-v),
            Node::Neg(inner) => *inner,
            a => Node::Neg(Box::new(a)),
        }
    }

    fn fun(f: Fun, a: Node, pos: usize) -> Node {
        match a.num() {
            Some(v) if f.apply(v).is_finite() => Node::Num(f.apply(v)),
            _ => Node::Fun(f, Box::new(a), pos),
        }
    }

    /// `a op b`, simplified where that cannot change a finite result.
    fn bin(op: Bin, a: Node, b: Node, pos: usize) -> Node {
        if let (Some(x), Some(y)) = (a.num(), b.num()) {
            let v = op.apply(x, y);
            if v.is_finite() {
                return Node::Num(v);
            }
        }
        match (op, a.num(), b.num()) {
            (Bin::Add, Some(0.0), _) => b,
            (Bin::Add | Bin::Sub, _, Some(0.0)) => a,
            (Bin::Sub, Some(0.0), _) => Node::neg(b),
            (Bin::Mul, Some(0.0), _) | (Bin::Mul, _, Some(0.0)) => Node::Num(0.0),
            (Bin::Mul, Some(1.0), _) => b,
            (Bin::Mul | Bin::Div | Bin::Pow, _, Some(1.0)) => a,
            (Bin::Div, Some(0.0), _) => Node::Num(0.0),
            (Bin::Pow, _, Some(0.0)) => Node::Num(1.0),
            _ => Node::Bin(op, Box::new(a), Box::new(b), pos),
        }
    }

    /// The exact partial derivative with respect to variable `var`.
    fn derivative(&self, var: usize) -> Node {
        use Node as N;
        let bin = Node::bin;
        match self {
            N::Num(_) => N::Num(0.0),
            N::Var(v) => N::Num(if *v == var { 1.0 } else { 0.0 }),
            N::Neg(a) => Node::neg(a.derivative(var)),
            N::IfLess(n) => {
                let [a, b, t, e] = &**n;
                N::IfLess(Box::new([
                    a.clone(),
                    b.clone(),
                    t.derivative(var),
                    e.derivative(var),
                ]))
            }
            N::Bin(op, a, b, p) => {
                let p = *p;
                let (a, b) = (&**a, &**b);
                let (da, db) = (a.derivative(var), b.derivative(var));
                match op {
                    Bin::Add => bin(Bin::Add, da, db, p),
                    Bin::Sub => bin(Bin::Sub, da, db, p),
                    Bin::Mul => bin(
                        Bin::Add,
                        bin(Bin::Mul, da, b.clone(), p),
                        bin(Bin::Mul, a.clone(), db, p),
                        p,
                    ),
                    Bin::Div => bin(
                        Bin::Div,
                        bin(
                            Bin::Sub,
                            bin(Bin::Mul, da, b.clone(), p),
                            bin(Bin::Mul, a.clone(), db, p),
                            p,
                        ),
                        bin(Bin::Mul, b.clone(), b.clone(), p),
                        p,
                    ),
                    Bin::Pow if !b.has_vars() => {
                        // c a^(c-1) a'
                        let c_minus_1 = bin(Bin::Sub, b.clone(), N::Num(1.0), p);
                        bin(
                            Bin::Mul,
                            bin(
                                Bin::Mul,
                                b.clone(),
                                bin(Bin::Pow, a.clone(), c_minus_1, p),
                                p,
                            ),
                            da,
                            p,
                        )
                    }
                    Bin::Pow => {
                        // a^b (b' ln a + b a' / a)
                        let ln_a = Node::fun(Fun::Ln, a.clone(), p);
                        let inner = bin(
                            Bin::Add,
                            bin(Bin::Mul, db, ln_a, p),
                            bin(Bin::Div, bin(Bin::Mul, b.clone(), da, p), a.clone(), p),
                            p,
                        );
                        bin(Bin::Mul, self.clone(), inner, p)
                    }
                    Bin::Min | Bin::Max => {
                        let (then, otherwise) = if *op == Bin::Min { (da, db) } else { (db, da) };
                        if then == otherwise {
                            then
                        } else {
                            N::IfLess(Box::new([a.clone(), b.clone(), then, otherwise]))
                        }
                    }
                }
            }
            N::Fun(f, a, p) => {
                let p = *p;
                let a = &**a;
                let da = a.derivative(var);
                if da.num() == Some(0.0) {
                    return N::Num(0.0);
                }
                let one_minus_a2 = || {
                    bin(
                        Bin::Sub,
                        N::Num(1.0),
                        bin(Bin::Mul, a.clone(), a.clone(), p),
                        p,
                    )
                };
                let outer = match f {
                    Fun::Sin => Node::fun(Fun::Cos, a.clone(), p),
                    Fun::Cos => Node::neg(Node::fun(Fun::Sin, a.clone(), p)),
                    Fun::Tan => {
                        let c = Node::fun(Fun::Cos, a.clone(), p);
                        bin(Bin::Div, N::Num(1.0), bin(Bin::Mul, c.clone(), c, p), p)
                    }
                    Fun::Asin => bin(
                        Bin::Div,
                        N::Num(1.0),
                        Node::fun(Fun::Sqrt, one_minus_a2(), p),
                        p,
                    ),
                    Fun::Acos => bin(
                        Bin::Div,
                        N::Num(-1.0),
                        Node::fun(Fun::Sqrt, one_minus_a2(), p),
                        p,
                    ),
                    Fun::Atan => bin(
                        Bin::Div,
                        N::Num(1.0),
                        bin(
                            Bin::Add,
                            N::Num(1.0),
                            bin(Bin::Mul, a.clone(), a.clone(), p),
                            p,
                        ),
                        p,
                    ),
                    Fun::Sqrt => bin(Bin::Div, N::Num(0.5), self.clone(), p),
                    Fun::Abs => Node::fun(Fun::Sign, a.clone(), p),
                    Fun::Exp => self.clone(),
                    Fun::Ln => bin(Bin::Div, N::Num(1.0), a.clone(), p),
                    Fun::Sign => N::Num(0.0),
                };
                bin(Bin::Mul, outer, da, p)
            }
        }
    }
}

// ------------------------------------------------------------------------- parsing ----

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Num(f64),
    Ident(String),
    Op(char),
}

/// Tokens with their 1-based character positions; the end of the formula is `len + 1`.
fn tokenize(text: &str) -> Result<Vec<(Token, usize)>, ExprError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let pos = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            let start = i;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            if i < chars.len() && chars[i] == '.' {
                i += 1;
                while i < chars.len() && chars[i].is_ascii_digit() {
                    i += 1;
                }
            }
            // An exponent only when digits follow: `2e` is the number 2 and then `e`.
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    while j < chars.len() && chars[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let s: String = chars[start..i].iter().collect();
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push((Token::Num(v), pos)),
                _ => return err(pos, format!("the number `{s}` is not a finite number")),
            }
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((Token::Ident(chars[start..i].iter().collect()), pos));
        } else if "+-*/^(),".contains(c) {
            out.push((Token::Op(c), pos));
            i += 1;
        } else {
            return err(
                pos,
                format!(
                    "unexpected character `{c}`; expected a number, a name, or one of + - * / ^ ( ) ,"
                ),
            );
        }
    }
    Ok(out)
}

const FUNCTIONS: &str = "sin, cos, tan, asin, acos, atan, sqrt, abs, exp, ln, pow, min, max";

struct Parser<'a> {
    tokens: Vec<(Token, usize)>,
    next: usize,
    end: usize,
    variables: &'a [&'a str],
    depth: usize,
}

fn describe(t: Option<&Token>) -> String {
    match t {
        None => "the end of the formula".into(),
        Some(Token::Num(v)) => format!("the number {v}"),
        Some(Token::Ident(s)) => format!("`{s}`"),
        Some(Token::Op(c)) => format!("`{c}`"),
    }
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.next).map(|(t, _)| t)
    }

    fn pos(&self) -> usize {
        self.tokens.get(self.next).map_or(self.end, |(_, p)| *p)
    }

    fn eat(&mut self, c: char) -> bool {
        if self.peek() == Some(&Token::Op(c)) {
            self.next += 1;
            true
        } else {
            false
        }
    }

    fn deeper(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return err(
                self.pos(),
                format!("the formula nests more than {MAX_DEPTH} levels deep"),
            );
        }
        Ok(())
    }

    fn sum(&mut self) -> Result<Node, ExprError> {
        let start = self.depth;
        self.deeper()?;
        let mut left = self.product()?;
        loop {
            let pos = self.pos();
            let op = if self.eat('+') {
                Bin::Add
            } else if self.eat('-') {
                Bin::Sub
            } else {
                break;
            };
            self.deeper()?;
            let right = self.product()?;
            left = Node::bin(op, left, right, pos);
        }
        self.depth = start;
        Ok(left)
    }

    fn product(&mut self) -> Result<Node, ExprError> {
        let start = self.depth;
        let mut left = self.unary()?;
        loop {
            let pos = self.pos();
            let op = if self.eat('*') {
                Bin::Mul
            } else if self.eat('/') {
                Bin::Div
            } else {
                break;
            };
            self.deeper()?;
            let right = self.unary()?;
            left = Node::bin(op, left, right, pos);
        }
        self.depth = start;
        Ok(left)
    }

    fn unary(&mut self) -> Result<Node, ExprError> {
        if self.eat('-') {
            self.deeper()?;
            let a = self.unary()?;
            self.depth -= 1;
            Ok(Node::neg(a))
        } else if self.eat('+') {
            self.unary()
        } else {
            self.power()
        }
    }

    fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.atom()?;
        let pos = self.pos();
        if self.eat('^') {
            self.deeper()?;
            let exponent = self.unary()?;
            self.depth -= 1;
            return Ok(Node::bin(Bin::Pow, base, exponent, pos));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Node, ExprError> {
        let pos = self.pos();
        let token = self.peek().cloned();
        match token {
            Some(Token::Num(v)) => {
                self.next += 1;
                Ok(Node::Num(v))
            }
            Some(Token::Op('(')) => {
                self.next += 1;
                let inner = self.sum()?;
                if !self.eat(')') {
                    return err(
                        self.pos(),
                        format!(
                            "expected `)` to close the `(` at character {pos}, found {}",
                            describe(self.peek())
                        ),
                    );
                }
                Ok(inner)
            }
            Some(Token::Ident(name)) => {
                self.next += 1;
                if self.peek() == Some(&Token::Op('(')) {
                    return self.call(&name, pos);
                }
                if let Some(k) = self.variables.iter().position(|v| *v == name) {
                    return Ok(Node::Var(k));
                }
                match name.as_str() {
                    "pi" => Ok(Node::Num(std::f64::consts::PI)),
                    "e" => Ok(Node::Num(std::f64::consts::E)),
                    _ if is_function(&name) => err(
                        self.pos(),
                        format!("expected `(` after the function `{name}`"),
                    ),
                    _ => err(
                        pos,
                        format!(
                            "unknown variable `{name}`; expected {}, pi or e",
                            self.variables.join(", ")
                        ),
                    ),
                }
            }
            other => err(
                pos,
                format!(
                    "expected a number, a variable, a function or `(`, found {}",
                    describe(other.as_ref())
                ),
            ),
        }
    }

    fn call(&mut self, name: &str, pos: usize) -> Result<Node, ExprError> {
        type Make = fn(Vec<Node>, usize) -> Node;
        let (arity, make): (usize, Make) = match name {
            "sin" => (1, |a, p| unary_call(Fun::Sin, a, p)),
            "cos" => (1, |a, p| unary_call(Fun::Cos, a, p)),
            "tan" => (1, |a, p| unary_call(Fun::Tan, a, p)),
            "asin" => (1, |a, p| unary_call(Fun::Asin, a, p)),
            "acos" => (1, |a, p| unary_call(Fun::Acos, a, p)),
            "atan" => (1, |a, p| unary_call(Fun::Atan, a, p)),
            "sqrt" => (1, |a, p| unary_call(Fun::Sqrt, a, p)),
            "abs" => (1, |a, p| unary_call(Fun::Abs, a, p)),
            "exp" => (1, |a, p| unary_call(Fun::Exp, a, p)),
            "ln" => (1, |a, p| unary_call(Fun::Ln, a, p)),
            "pow" => (2, |a, p| binary_call(Bin::Pow, a, p)),
            "min" => (2, |a, p| binary_call(Bin::Min, a, p)),
            "max" => (2, |a, p| binary_call(Bin::Max, a, p)),
            _ => {
                return err(
                    pos,
                    format!("unknown function `{name}`; expected one of {FUNCTIONS}"),
                );
            }
        };
        let open = self.pos();
        self.next += 1; // the `(`
        self.deeper()?;
        let mut args = vec![self.sum()?];
        while self.eat(',') {
            args.push(self.sum()?);
        }
        self.depth -= 1;
        if !self.eat(')') {
            return err(
                self.pos(),
                format!(
                    "expected `)` to close the `(` at character {open}, found {}",
                    describe(self.peek())
                ),
            );
        }
        if args.len() != arity {
            return err(
                pos,
                format!(
                    "`{name}` takes {arity} argument{}, found {}",
                    if arity == 1 { "" } else { "s" },
                    args.len()
                ),
            );
        }
        Ok(make(args, pos))
    }
}

fn is_function(name: &str) -> bool {
    FUNCTIONS.split(", ").any(|f| f == name)
}

fn unary_call(f: Fun, mut args: Vec<Node>, pos: usize) -> Node {
    Node::fun(f, args.remove(0), pos)
}

fn binary_call(op: Bin, mut args: Vec<Node>, pos: usize) -> Node {
    let b = args.remove(1);
    Node::bin(op, args.remove(0), b, pos)
}

// ---------------------------------------------------------------------- evaluation ----

/// One operation of a compiled [`Program`]: its operands are earlier slots.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    Num(f64),
    Var(usize),
    Neg(usize),
    Bin(Bin, usize, usize),
    /// `a^n` for a constant integer `n`, by multiplication.
    Powi(usize, i32),
    Fun(Fun, usize),
    IfLess([usize; 4]),
}

/// The identity of an operation, for sharing common subexpressions (numbers by their bits).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Num(u64),
    Var(usize),
    Neg(usize),
    Bin(u8, usize, usize),
    Powi(usize, i32),
    Fun(u8, usize),
    IfLess([usize; 4]),
}

/// Several formulas compiled into one program of slots in dependency order, every common
/// subexpression computed once (`sin(pi*x)` appears in the gyroid's `f` and in two of its
/// partial derivatives, and is evaluated once for all three).
///
/// Evaluation runs the program over a block of points, one operation at a time over all of
/// them, and keeps a slot that has the same value at every point (it depends only on
/// variables given as one value, such as `y` and `z` along an x row) as one number: along a
/// row of the gyroid's samples only `sin(pi*x)` and `cos(pi*x)` are computed per point.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    ops: Vec<Op>,
    outputs: Vec<usize>,
}

/// Points per block, at most: a block's slots take `ops * lanes * 8` bytes, kept below 1 MB.
const BLOCK_BYTES: usize = 1 << 20;

impl Program {
    /// The program that computes `formulas`, in order.
    #[must_use]
    pub fn new(formulas: &[&Formula]) -> Self {
        let mut p = Program {
            ops: Vec::new(),
            outputs: Vec::new(),
        };
        let mut seen = std::collections::HashMap::new();
        for f in formulas {
            let out = p.add(&f.tree, &mut seen);
            p.outputs.push(out);
        }
        p
    }

    fn push(
        &mut self,
        op: Op,
        key: Key,
        seen: &mut std::collections::HashMap<Key, usize>,
    ) -> usize {
        *seen.entry(key).or_insert_with(|| {
            self.ops.push(op);
            self.ops.len() - 1
        })
    }

    /// Appends `n` (whose depth the parser bounds) and returns its slot.
    fn add(&mut self, n: &Node, seen: &mut std::collections::HashMap<Key, usize>) -> usize {
        match n {
            Node::Num(v) => self.push(Op::Num(*v), Key::Num(v.to_bits()), seen),
            Node::Var(k) => self.push(Op::Var(*k), Key::Var(*k), seen),
            Node::Neg(a) => {
                let a = self.add(a, seen);
                self.push(Op::Neg(a), Key::Neg(a), seen)
            }
            Node::Bin(Bin::Pow, a, b, _)
                if b.num().is_some_and(|e| e == e.trunc() && e.abs() <= 64.0) =>
            {
                let e = b.num().unwrap_or(1.0) as i32;
                let a = self.add(a, seen);
                self.push(Op::Powi(a, e), Key::Powi(a, e), seen)
            }
            Node::Bin(op, a, b, _) => {
                let (a, b) = (self.add(a, seen), self.add(b, seen));
                self.push(Op::Bin(*op, a, b), Key::Bin(*op as u8, a, b), seen)
            }
            Node::Fun(f, a, _) => {
                let a = self.add(a, seen);
                self.push(Op::Fun(*f, a), Key::Fun(*f as u8, a), seen)
            }
            Node::IfLess(m) => {
                let s = [0, 1, 2, 3].map(|k| self.add(&m[k], seen));
                self.push(Op::IfLess(s), Key::IfLess(s), seen)
            }
        }
    }

    /// Evaluates every output at `n` points: variable `k` at point `i` is `vars[k][i]`, or
    /// `vars[k][0]` at every point when `vars[k]` has one element; output `o` goes to
    /// `out[o][..n]`.
    pub fn eval(&self, vars: &[&[f64]], out: &mut [&mut [f64]]) {
        let n = out.first().map_or(0, |o| o.len());
        let block = (BLOCK_BYTES / 8 / self.ops.len().max(1)).clamp(1, n.max(1));
        let mut slots = vec![0.0f64; self.ops.len() * block];
        let mut uniform = vec![false; self.ops.len()];
        let mut start = 0;
        while start < n {
            let len = block.min(n - start);
            let cols: Vec<&[f64]> = vars
                .iter()
                .map(|v| match v.len() {
                    1 => *v,
                    _ => v.get(start..start + len).unwrap_or(&[f64::NAN]),
                })
                .collect();
            self.eval_block(&cols, len, &mut slots, &mut uniform, &[]);
            for (o, &slot) in out.iter_mut().zip(&self.outputs) {
                let dst = &mut o[start..start + len];
                if uniform[slot] {
                    dst.fill(slots[slot * block]);
                } else {
                    dst.copy_from_slice(&slots[slot * block..slot * block + len]);
                }
            }
            start += len;
        }
    }

    /// One block of `len` points; slot `i` is `slots[i * stride ..]`, `stride = slots.len() /
    /// ops.len()`. Operations `i` with `keep[i]` are not run: their slots hold their values.
    fn eval_block(
        &self,
        vars: &[&[f64]],
        len: usize,
        slots: &mut [f64],
        uniform: &mut [bool],
        keep: &[bool],
    ) {
        let stride = slots.len() / self.ops.len().max(1);
        for (i, op) in self.ops.iter().enumerate() {
            if keep.get(i) == Some(&true) {
                continue;
            }
            let (done, rest) = slots.split_at_mut(i * stride);
            let dst = &mut rest[..len];
            // Operand `a` as one number (uniform) or per point.
            let get = |a: usize| -> (bool, &[f64]) {
                (
                    uniform[a],
                    &done[a * stride..a * stride + if uniform[a] { 1 } else { len }],
                )
            };
            let unary = |a: usize, dst: &mut [f64], f: &dyn Fn(f64) -> f64| -> bool {
                let (u, src) = get(a);
                if u {
                    dst[0] = f(src[0]);
                } else {
                    for (d, s) in dst.iter_mut().zip(src) {
                        *d = f(*s);
                    }
                }
                u
            };
            uniform[i] = match *op {
                Op::Num(v) => {
                    dst[0] = v;
                    true
                }
                Op::Var(k) => match vars.get(k) {
                    Some(v) if v.len() == len && len > 1 => {
                        dst.copy_from_slice(v);
                        false
                    }
                    Some(v) => {
                        dst[0] = v.first().copied().unwrap_or(f64::NAN);
                        true
                    }
                    None => {
                        dst[0] = f64::NAN;
                        true
                    }
                },
                Op::Neg(a) => unary(a, dst, &|x| -x),
                Op::Fun(f, a) => unary(a, dst, &|x| f.apply(x)),
                Op::Powi(a, e) => match e {
                    2 => unary(a, dst, &|x| x * x),
                    3 => unary(a, dst, &|x| x * x * x),
                    4 => unary(a, dst, &|x| (x * x) * (x * x)),
                    e => unary(a, dst, &|x| x.powi(e)),
                },
                Op::Bin(op, a, b) => {
                    let ((ua, sa), (ub, sb)) = (get(a), get(b));
                    match (ua, ub) {
                        (true, true) => dst[0] = op.apply(sa[0], sb[0]),
                        (true, false) => {
                            let x = sa[0];
                            match op {
                                Bin::Add => dst.iter_mut().zip(sb).for_each(|(d, y)| *d = x + y),
                                Bin::Sub => dst.iter_mut().zip(sb).for_each(|(d, y)| *d = x - y),
                                Bin::Mul => dst.iter_mut().zip(sb).for_each(|(d, y)| *d = x * y),
                                op => dst
                                    .iter_mut()
                                    .zip(sb)
                                    .for_each(|(d, y)| *d = op.apply(x, *y)),
                            }
                        }
                        (false, true) => {
                            let y = sb[0];
                            match op {
                                Bin::Add => dst.iter_mut().zip(sa).for_each(|(d, x)| *d = x + y),
                                Bin::Sub => dst.iter_mut().zip(sa).for_each(|(d, x)| *d = x - y),
                                Bin::Mul => dst.iter_mut().zip(sa).for_each(|(d, x)| *d = x * y),
                                op => dst
                                    .iter_mut()
                                    .zip(sa)
                                    .for_each(|(d, x)| *d = op.apply(*x, y)),
                            }
                        }
                        (false, false) => {
                            let pairs = dst.iter_mut().zip(sa.iter().zip(sb));
                            match op {
                                Bin::Add => pairs.for_each(|(d, (x, y))| *d = x + y),
                                Bin::Sub => pairs.for_each(|(d, (x, y))| *d = x - y),
                                Bin::Mul => pairs.for_each(|(d, (x, y))| *d = x * y),
                                Bin::Div => pairs.for_each(|(d, (x, y))| *d = x / y),
                                op => pairs.for_each(|(d, (x, y))| *d = op.apply(*x, *y)),
                            }
                        }
                    }
                    ua && ub
                }
                Op::IfLess(s) => {
                    let parts = s.map(get);
                    if parts.iter().all(|(u, _)| *u) {
                        let [a, b, t, e] = parts.map(|(_, v)| v[0]);
                        dst[0] = if a < b { t } else { e };
                        true
                    } else {
                        let at = |(u, v): (bool, &[f64]), k: usize| if u { v[0] } else { v[k] };
                        for (k, d) in dst.iter_mut().enumerate() {
                            let [a, b, t, e] = parts.map(|p| at(p, k));
                            *d = if a < b { t } else { e };
                        }
                        false
                    }
                }
            };
        }
    }
}

/// A [`Program`] of variables `x, ...` evaluated row by row along one fixed column of `x`
/// values, the other variables one value per row (a sampling grid's x rows): the operations
/// that depend on `x` alone are computed once, for all rows.
pub struct Rows<'a> {
    program: &'a Program,
    /// Operations computed once (they depend on no variable but `x`).
    keep: Vec<bool>,
    slots: Vec<f64>,
    uniform: Vec<bool>,
    x: &'a [f64],
}

impl<'a> Rows<'a> {
    /// Rows along `x` (at most 4096 points; longer columns are evaluated without the cache).
    #[must_use]
    pub fn new(program: &'a Program, x: &'a [f64]) -> Self {
        let n = program.ops.len();
        let mut depends = vec![0u32; n]; // bit k: depends on variable k (k < 32)
        for (i, op) in program.ops.iter().enumerate() {
            depends[i] = match *op {
                Op::Num(_) => 0,
                Op::Var(k) => 1u32.checked_shl(k as u32).unwrap_or(0),
                Op::Neg(a) | Op::Powi(a, _) | Op::Fun(_, a) => depends[a],
                Op::Bin(_, a, b) => depends[a] | depends[b],
                Op::IfLess(s) => s.iter().fold(0, |m, &a| m | depends[a]),
            };
        }
        let fits = x.len() <= 4096 && n * x.len() * 8 <= BLOCK_BYTES;
        let keep: Vec<bool> = depends.iter().map(|d| fits && d & !1 == 0).collect();
        let mut rows = Rows {
            program,
            keep: vec![false; n],
            slots: vec![0.0; n * x.len().max(1)],
            uniform: vec![false; n],
            x,
        };
        if fits {
            // The other variables as NaN: the kept operations do not read them.
            let nan = [f64::NAN];
            let vars: Vec<&[f64]> = std::iter::once(x)
                .chain(std::iter::repeat_n(&nan[..], 31))
                .collect();
            program.eval_block(&vars, x.len(), &mut rows.slots, &mut rows.uniform, &[]);
            rows.keep = keep;
        }
        rows
    }

    /// The first output at every `x` of the column, with `others` (one value each) as the
    /// variables after `x`, into `out` (as long as the column).
    pub fn eval(&mut self, others: &[f64], out: &mut [f64]) {
        let mut vars: Vec<&[f64]> = vec![self.x];
        vars.extend(others.iter().map(std::slice::from_ref));
        if !self.keep.iter().any(|k| *k) {
            self.program.eval(&vars, &mut [out]);
            return;
        }
        let len = self.x.len();
        self.program
            .eval_block(&vars, len, &mut self.slots, &mut self.uniform, &self.keep);
        let slot = self.program.outputs.first().copied().unwrap_or(0);
        if self.uniform[slot] {
            out.fill(self.slots[slot * len]);
        } else {
            out.copy_from_slice(&self.slots[slot * len..slot * len + len]);
        }
    }
}

/// A parsed, validated formula of the variables it was parsed with, ready to evaluate and to
/// differentiate.
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    tree: Node,
    program: Program,
    variables: usize,
}

impl Formula {
    /// Parses `text` over `variables` (e.g. `["x", "y", "z"]`).
    ///
    /// # Errors
    ///
    /// [`ExprError`] with the character position of the first problem: a malformed formula,
    /// an unknown name, a wrong argument count, a formula longer than
    /// [`MAX_FORMULA_CHARS`] or nested more than 100 levels deep.
    pub fn parse(text: &str, variables: &[&str]) -> Result<Self, ExprError> {
        let len = text.chars().count();
        if len > MAX_FORMULA_CHARS {
            return err(
                MAX_FORMULA_CHARS + 1,
                format!("the formula has {len} characters; expected at most {MAX_FORMULA_CHARS}"),
            );
        }
        let tokens = tokenize(text)?;
        let mut parser = Parser {
            tokens,
            next: 0,
            end: len + 1,
            variables,
            depth: 0,
        };
        let tree = parser.sum()?;
        if let Some(t) = parser.peek() {
            return err(
                parser.pos(),
                format!(
                    "expected an operator (+ - * / ^) or the end of the formula, found {}",
                    describe(Some(t))
                ),
            );
        }
        Ok(Self::from_tree(tree, variables.len()))
    }

    fn from_tree(tree: Node, variables: usize) -> Self {
        let mut formula = Formula {
            tree,
            program: Program {
                ops: Vec::new(),
                outputs: Vec::new(),
            },
            variables,
        };
        formula.program = Program::new(&[&formula]);
        formula
    }

    /// The exact partial derivative with respect to variable number `var`.
    ///
    /// # Errors
    ///
    /// When the derivative would have more than 200000 nodes (position 1).
    pub fn derivative(&self, var: usize) -> Result<Formula, ExprError> {
        let d = self.tree.derivative(var);
        if d.count() > MAX_NODES {
            return err(
                1,
                format!(
                    "the formula's derivative is too large to evaluate (more than {MAX_NODES} operations)"
                ),
            );
        }
        Ok(Self::from_tree(d, self.variables))
    }

    /// Whether the formula is a constant (uses no variable).
    #[must_use]
    pub fn is_constant(&self) -> bool {
        !self.tree.has_vars()
    }

    /// The value at one point: `vars[k]` is variable `k`.
    #[must_use]
    pub fn eval(&self, vars: &[f64]) -> f64 {
        let columns: Vec<&[f64]> = vars.iter().map(std::slice::from_ref).collect();
        let mut out = [0.0];
        self.eval_rows(&columns, &mut out);
        out[0]
    }

    /// Evaluates at `out.len()` points at once: variable `k` at point `i` is `vars[k][i]`, or
    /// `vars[k][0]` for every point when `vars[k]` has one element (see [`Program`]).
    pub fn eval_rows(&self, vars: &[&[f64]], out: &mut [f64]) {
        self.program.eval(vars, &mut [out]);
    }

    /// The compiled program of this formula alone.
    #[must_use]
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Where the value at `vars` first becomes non-finite: the 1-based character of the
    /// innermost operation whose operands are finite and whose result is not (`None` when the
    /// value is finite).
    #[must_use]
    pub fn undefined_at(&self, vars: &[f64]) -> Option<usize> {
        fn walk(n: &Node, vars: &[f64]) -> Result<f64, usize> {
            let check = |v: f64, pos: usize| if v.is_finite() { Ok(v) } else { Err(pos) };
            match n {
                Node::Num(v) => Ok(*v),
                Node::Var(k) => Ok(vars.get(*k).copied().unwrap_or(f64::NAN)),
                Node::Neg(a) => walk(a, vars).map(|v| -v),
                Node::Bin(op, a, b, p) => {
                    let (a, b) = (walk(a, vars)?, walk(b, vars)?);
                    check(op.apply(a, b), *p)
                }
                Node::Fun(f, a, p) => check(f.apply(walk(a, vars)?), *p),
                Node::IfLess(m) => {
                    let [a, b, t, e] = &**m;
                    let (a, b, t, e) = (
                        walk(a, vars)?,
                        walk(b, vars)?,
                        walk(t, vars)?,
                        walk(e, vars)?,
                    );
                    Ok(if a < b { t } else { e })
                }
            }
        }
        walk(&self.tree, vars)
            .err()
            .or(if self.eval(vars).is_finite() {
                None
            } else {
                Some(1)
            })
    }
}

impl fmt::Display for Bin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Bin::Add => "+",
            Bin::Sub => "-",
            Bin::Mul => "*",
            Bin::Div => "/",
            Bin::Pow => "^",
            Bin::Min => "min",
            Bin::Max => "max",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XYZ: &[&str] = &["x", "y", "z"];

    fn f(text: &str) -> Formula {
        Formula::parse(text, XYZ).unwrap()
    }

    fn error(text: &str) -> ExprError {
        Formula::parse(text, XYZ).unwrap_err()
    }

    #[test]
    fn values_follow_precedence_and_associativity() {
        let p = [2.0, 3.0, 0.5];
        for (text, expected) in [
            ("1 + 2 * 3", 7.0),
            ("2^3^2", 512.0),
            ("-x^2", -4.0),
            ("2^-1", 0.5),
            ("(x + y) * z", 2.5),
            ("x / y / z", 2.0 / 3.0 / 0.5),
            ("pow(x, y) + min(x, y) - max(x, z)", 8.0 + 2.0 - 2.0),
            ("abs(-y) + sqrt(4) + ln(e) + exp(0)", 3.0 + 2.0 + 1.0 + 1.0),
            ("sin(pi / 2) + cos(0) + tan(0) + atan(1) * 4 - pi", 2.0),
            ("asin(1) + acos(1)", std::f64::consts::FRAC_PI_2),
            ("1.5e1 + .5 + 2E-1", 15.7),
        ] {
            let v = f(text).eval(&p);
            assert!((v - expected).abs() < 1e-12, "{text}: {v} != {expected}");
        }
    }

    #[test]
    fn errors_give_the_character_position() {
        let e = error("cos(x");
        assert_eq!(e.position, 6, "{e}");
        assert!(
            e.message.contains("`)`") && e.message.contains("character 4"),
            "{e}"
        );
        let e = error("x^^2");
        assert_eq!(e.position, 3, "{e}");
        let e = error("x + w");
        assert_eq!(e.position, 5);
        assert!(e.message.contains("unknown variable `w`"), "{e}");
        let e = error("foo(x)");
        assert!(
            e.position == 1 && e.message.contains("unknown function `foo`"),
            "{e}"
        );
        let e = error("min(x)");
        assert!(e.message.contains("takes 2 arguments"), "{e}");
        let e = error("2x");
        assert_eq!(e.position, 2, "{e}");
        let e = error("x $ y");
        assert_eq!(e.position, 3, "{e}");
        let e = error("");
        assert_eq!(e.position, 1, "{e}");
        let e = error("sin");
        assert!(e.message.contains("expected `(`"), "{e}");
        let e = error(&"(".repeat(200));
        assert!(e.message.contains("nests more than"), "{e}");
        let e = error(&"x+".repeat(1500));
        assert!(e.message.contains("characters"), "{e}");
    }

    /// Central differences of the value agree with the symbolic derivative.
    #[test]
    fn derivatives_match_central_differences() {
        let p = [0.7, -0.4, 1.3];
        for text in [
            "x^2 + y^2 + z^2 - 1",
            "sin(x) * cos(y) + sin(y) * cos(z) + sin(z) * cos(x)",
            "x / (1 + y^2) - tan(z) + asin(x / 2) + acos(y) + atan(z)",
            "sqrt(x^2 + y^2) * exp(z) + ln(z)",
            "abs(y)^3 + pow(z, x) + min(x, y) * max(y, z)",
            "(x^2 + 9/4 * z^2 + y^2 - 1)^3 - x^2 * y^3 - 9/80 * z^2 * y^3",
        ] {
            let formula = f(text);
            for var in 0..3 {
                let d = formula.derivative(var).unwrap().eval(&p);
                let h = 1e-6;
                let (mut a, mut b) = (p, p);
                a[var] += h;
                b[var] -= h;
                let numeric = (formula.eval(&a) - formula.eval(&b)) / (2.0 * h);
                assert!(
                    (d - numeric).abs() < 1e-6 * (1.0 + d.abs()),
                    "{text} d/d{var}: {d} vs {numeric}"
                );
            }
        }
    }

    #[test]
    fn derivatives_are_finite_where_the_function_is_smooth() {
        // x^2 at x < 0 (no ln of a negative base); |x|^4 at 0 (sign(0) = 0).
        assert_eq!(
            f("x^2").derivative(0).unwrap().eval(&[-3.0, 0.0, 0.0]),
            -6.0
        );
        assert_eq!(
            f("abs(x)^4").derivative(0).unwrap().eval(&[0.0, 0.0, 0.0]),
            0.0
        );
        assert_eq!(f("y * z").derivative(0).unwrap(), f("0"));
    }

    #[test]
    fn rows_evaluate_like_points() {
        let formula = f("sin(3 * x) + y * min(x, z)");
        let xs = [0.0, 0.5, 1.0, -2.0];
        let mut out = [0.0; 4];
        formula.eval_rows(&[&xs, &[0.25], &[0.75]], &mut out);
        for (x, v) in xs.iter().zip(out) {
            assert_eq!(v, formula.eval(&[*x, 0.25, 0.75]));
        }
        // Rows keep what depends on x alone across rows, and give the same values.
        let mut rows = Rows::new(formula.program(), &xs);
        for (y, z) in [(0.25, 0.75), (-1.0, 2.0), (0.0, -3.0)] {
            rows.eval(&[y, z], &mut out);
            for (x, v) in xs.iter().zip(out) {
                assert_eq!(v, formula.eval(&[*x, y, z]), "({x}, {y}, {z})");
            }
        }
        // Several formulas in one program share subexpressions and give each its value.
        let (a, b) = (f("sin(x) * cos(y)"), f("sin(x) + z * cos(y)"));
        let both = Program::new(&[&a, &b]);
        assert!(both.ops.len() < a.program.ops.len() + b.program.ops.len());
        let (mut oa, mut ob) = ([0.0; 4], [0.0; 4]);
        both.eval(&[&xs, &[0.5], &[2.0]], &mut [&mut oa, &mut ob]);
        for (i, x) in xs.iter().enumerate() {
            assert_eq!(oa[i], a.eval(&[*x, 0.5, 2.0]));
            assert_eq!(ob[i], b.eval(&[*x, 0.5, 2.0]));
        }
    }

    #[test]
    fn undefined_points_name_the_operation() {
        let formula = f("1 + sqrt(x - 2)");
        assert_eq!(formula.undefined_at(&[3.0, 0.0, 0.0]), None);
        assert_eq!(formula.undefined_at(&[1.0, 0.0, 0.0]), Some(5));
        assert_eq!(f("x / y").undefined_at(&[1.0, 0.0, 0.0]), Some(3));
    }
}
