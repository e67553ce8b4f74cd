//! A fast reader for the common genome line of `simulate --genomes`: a flat JSON object of
//! the genome's number and number-array fields, as `gen_genomes.py` and the searches write
//! them. It gives the [`Genome`] the serde parser gives, or `None` for anything else (a
//! robot, a null, an unknown or repeated key, an escape, a number it does not read the
//! same way for certain, text that is not JSON), and the caller then parses the line the
//! general way, errors and all. It exists because parsing through serde is a visible share
//! of a one-thread `simulate --genomes` run.

use crate::model::Genome;

/// The genome on `line`, or `None` where the general parser must decide.
pub(super) fn parse(line: &str) -> Option<Genome> {
    let mut reader = Reader { text: line, at: 0 };
    let mut genome = Genome {
        y_b0: f64::NAN,
        ..Genome::prototype(0.0)
    };
    let mut seen = 0u16;
    reader.skip_space();
    reader.expect(b'{')?;
    reader.skip_space();
    // (`{}` fails at its first key: the general parser names the missing y_b0.)
    loop {
        let key = reader.key()?;
        reader.skip_space();
        reader.expect(b':')?;
        reader.skip_space();
        let field = FIELDS.iter().position(|&name| name == key)?;
        if seen & (1 << field) != 0 {
            return None;
        }
        seen |= 1 << field;
        match key {
            b"y_b0" => genome.y_b0 = reader.number()?,
            b"x_f0" => genome.x_f0 = reader.number()?,
            b"i_h" => genome.i_h = Some(reader.numbers()?),
            b"t_h" => genome.t_h = reader.numbers()?,
            b"i_k" => genome.i_k = Some(reader.numbers()?),
            b"t_k" => genome.t_k = reader.numbers()?,
            b"rho" => genome.rho = reader.small_integer()?,
            b"n_h" => genome.n_h = reader.number()?,
            b"n_k" => genome.n_k = reader.number()?,
            b"K_t" => genome.k_t = reader.number()?,
            b"K_s" => genome.k_s = reader.number()?,
            _ => return None,
        }
        reader.skip_space();
        match reader.next()? {
            b',' => reader.skip_space(),
            b'}' => break,
            _ => return None,
        }
    }
    reader.skip_space();
    // y_b0 is required; anything after the object is for the general parser to report.
    (seen & 1 != 0 && reader.at == reader.text.len()).then_some(genome)
}

/// The keys read here, `y_b0` first (the one without a default).
const FIELDS: [&[u8]; 11] = [
    b"y_b0", b"x_f0", b"i_h", b"t_h", b"i_k", b"t_k", b"rho", b"n_h", b"n_k", b"K_t", b"K_s",
];

struct Reader<'a> {
    text: &'a str,
    at: usize,
}

impl<'a> Reader<'a> {
    fn bytes(&self) -> &'a [u8] {
        self.text.as_bytes()
    }

    fn peek(&self) -> Option<u8> {
        self.bytes().get(self.at).copied()
    }

    fn next(&mut self) -> Option<u8> {
        let byte = self.peek()?;
        self.at += 1;
        Some(byte)
    }

    fn expect(&mut self, byte: u8) -> Option<()> {
        (self.next()? == byte).then_some(())
    }

    /// JSON's whitespace.
    fn skip_space(&mut self) {
        while let Some(b' ' | b'\t' | b'\n' | b'\r') = self.peek() {
            self.at += 1;
        }
    }

    /// A key without escapes.
    fn key(&mut self) -> Option<&'a [u8]> {
        self.expect(b'"')?;
        let start = self.at;
        loop {
            match self.next()? {
                b'"' => return Some(&self.bytes()[start..self.at - 1]),
                b'\\' => return None,
                _ => {}
            }
        }
    }

    /// A JSON number token: its text and whether it is an integer (no fraction, no
    /// exponent), checked against JSON's grammar.
    fn token(&mut self) -> Option<(&'a str, bool)> {
        let start = self.at;
        if self.peek() == Some(b'-') {
            self.at += 1;
        }
        match self.next()? {
            b'0' => {}
            b'1'..=b'9' => self.digits(),
            _ => return None,
        }
        let mut integer = true;
        if self.peek() == Some(b'.') {
            self.at += 1;
            self.digit()?;
            self.digits();
            integer = false;
        }
        if let Some(b'e' | b'E') = self.peek() {
            self.at += 1;
            if let Some(b'+' | b'-') = self.peek() {
                self.at += 1;
            }
            self.digit()?;
            self.digits();
            integer = false;
        }
        // The token is ASCII (digits, signs, a point, an exponent mark): its ends are
        // character boundaries.
        Some((self.text.get(start..self.at)?, integer))
    }

    fn digit(&mut self) -> Option<()> {
        self.next()?.is_ascii_digit().then_some(())
    }

    fn digits(&mut self) {
        while self.peek().is_some_and(|b| b.is_ascii_digit()) {
            self.at += 1;
        }
    }

    /// An `f64` field's value, where it is certainly what serde_json reads: a float token
    /// correctly rounded (as serde_json's `float_roundtrip` parses it), finite and not an
    /// underflow to zero; an integer token of at most 15 digits (exact in an `f64`) other
    /// than −0.
    fn number(&mut self) -> Option<f64> {
        let (text, integer) = self.token()?;
        let x: f64 = text.parse().ok()?;
        let certain = if integer {
            text.len() - usize::from(x < 0.0) <= 15 && text != "-0"
        } else {
            x.is_finite() && (x != 0.0 || !text.bytes().any(|b| (b'1'..=b'9').contains(&b)))
        };
        certain.then_some(x)
    }

    /// An array of numbers.
    fn numbers(&mut self) -> Option<Vec<f64>> {
        self.expect(b'[')?;
        let mut values = Vec::with_capacity(4);
        self.skip_space();
        if self.peek()? == b']' {
            self.at += 1;
            return Some(values);
        }
        loop {
            values.push(self.number()?);
            self.skip_space();
            match self.next()? {
                b',' => self.skip_space(),
                b']' => return Some(values),
                _ => return None,
            }
        }
    }

    /// A `u8` field's value: an integer token 0–255 without a sign.
    fn small_integer(&mut self) -> Option<u8> {
        let (text, integer) = self.token()?;
        if !integer || text.starts_with('-') {
            return None;
        }
        text.parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::parse;

    /// What the general parser gives, as bits (a float's sign and NaN kept apart).
    fn general(line: &str) -> Option<String> {
        crate::json::parse::<crate::model::Genome>(line.as_bytes())
            .ok()
            .map(|genome| bits(&genome))
    }

    fn bits(genome: &crate::model::Genome) -> String {
        let list = |values: &[f64]| -> Vec<u64> { values.iter().map(|x| x.to_bits()).collect() };
        format!(
            "{} {} {:?} {:?} {:?} {:?} {} {} {} {} {} {:?}",
            genome.y_b0.to_bits(),
            genome.x_f0.to_bits(),
            genome.i_h.as_deref().map(list),
            list(&genome.t_h),
            genome.i_k.as_deref().map(list),
            list(&genome.t_k),
            genome.rho,
            genome.n_h.to_bits(),
            genome.n_k.to_bits(),
            genome.k_t.to_bits(),
            genome.k_s.to_bits(),
            genome.robot,
        )
    }

    /// Every line the fast reader takes, the general parser reads to the same bits; and it
    /// takes the usual lines. Lines are built from random fields, numbers in many spellings
    /// (integers, fractions, exponents, −0, long mantissas, huge and tiny ones) and random
    /// damage (a character dropped, doubled or changed, a key repeated or unknown, a null, a
    /// robot, trailing text).
    #[test]
    fn what_the_fast_reader_takes_the_general_parser_reads_the_same() {
        let mut next = crate::cli::xorshift(0x2545_f491_4f6c_dd1d_u64);
        let spellings = [
            "0",
            "-0",
            "1",
            "-1",
            "12",
            "0.5",
            "-0.25",
            "1e3",
            "1E-3",
            "2.5e+2",
            "-0.0",
            "1e400",
            "-1e400",
            "1e-400",
            "5e-324",
            "123456789012345",
            "1234567890123456",
            "12345678901234567890",
            "0.1000000000000000055511151231257827",
            "007",
            "1.",
            ".5",
            "+1",
            "1e",
            "-",
            "0x10",
            "NaN",
            "255",
            "256",
            "2",
        ];
        let fields = [
            "y_b0", "x_f0", "i_h", "t_h", "i_k", "t_k", "rho", "n_h", "n_k", "K_t", "K_s",
        ];
        let (mut taken, mut valid) = (0, 0);
        for case in 0..40_000 {
            let number = |next: &mut dyn FnMut() -> u64| -> String {
                let r = next();
                if r.is_multiple_of(3) {
                    spellings[(r >> 8) as usize % spellings.len()].to_owned()
                } else if r % 3 == 1 {
                    format!("{}", f64::from_bits(next()) % 1e3)
                } else {
                    format!("{:?}", (r >> 11) as f64 / (1u64 << 53) as f64 * 0.3)
                }
            };
            let mut parts = Vec::new();
            for (i, field) in fields.iter().enumerate() {
                if i > 0 && next().is_multiple_of(3) {
                    continue;
                }
                let value = if field.starts_with("i_") || field.starts_with("t_") {
                    let n = next() % 4;
                    let items: Vec<String> = (0..n).map(|_| number(&mut next)).collect();
                    format!(
                        "[{}]",
                        items.join(if next().is_multiple_of(2) { ", " } else { "," })
                    )
                } else if *field == "rho" {
                    ["0", "1", "1.0", "-0", "2", "300"][next() as usize % 6].to_owned()
                } else {
                    number(&mut next)
                };
                parts.push(format!("\"{field}\": {value}"));
            }
            if next().is_multiple_of(8) {
                parts.push(format!("\"{}\": 1", fields[next() as usize % fields.len()]));
            }
            if next().is_multiple_of(16) {
                parts.push(
                    ["\"robot\": {}", "\"x\": 1", "\"y_b0\": null"][next() as usize % 3].into(),
                );
            }
            let mut line = format!("{{{}}}", parts.join(", "));
            if next().is_multiple_of(4) {
                // Damage: drop, double or change one byte.
                let mut bytes = line.into_bytes();
                let at = next() as usize % bytes.len();
                match next() % 3 {
                    0 => {
                        bytes.remove(at);
                    }
                    1 => bytes.insert(at, bytes[at]),
                    _ => {
                        let junk = b" ,:[]{}\"e.-0\\x";
                        bytes[at] = junk[next() as usize % junk.len()];
                    }
                }
                line = String::from_utf8_lossy(&bytes).into_owned();
            }
            if next().is_multiple_of(8) {
                line = format!(" \t{line}\r\n ");
            }
            let general = general(&line);
            valid += usize::from(general.is_some());
            if let Some(fast) = parse(&line) {
                taken += 1;
                assert_eq!(Some(bits(&fast)), general, "case {case}: {line}");
            }
        }
        // The usual lines are taken: most valid lines here are ones it reads.
        assert!(
            taken * 10 > valid * 6,
            "taken {taken} of {valid} valid lines"
        );
        let line = r#"{"y_b0": 0.05072927695961552, "i_h": [-1.3161225061213893, -6.811855276658344], "t_h": [0.40655268318695004], "i_k": [3.1196448367761977, -1.1880150531541047], "t_k": [0.385502442560171]}"#;
        assert_eq!(parse(line).map(|g| bits(&g)), general(line));
        assert!(parse(line).is_some());
    }
}
