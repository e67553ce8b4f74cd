//! The population inside a serialised [`TrialState`](super::TrialState): every genome and
//! fitness as the little-endian bytes of its `f64`s, LZ4-compressed, in base64. Exact like
//! the decimal form (bits are bits), but a fraction of the time to write and of the bytes —
//! and a checkpoint is written every generation. A GA population repeats itself (elites,
//! crossover children made of their parents' genes, clones), so LZ4 takes a paper-scale
//! population of 9.6 kB to 3–5 kB after the first few generations, about 9.5 kB at the
//! start. Reading accepts the uncompressed packed form (no `codec`) and the plain form (a
//! list of `{"genome", "fitness"}`), which older checkpoints and irregular populations use.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::Individual;

/// `individuals` records of `genes` genome values and one fitness (NaN: not yet known).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Packed {
    genes: usize,
    individuals: usize,
    /// How `data` is compressed: `"lz4"` (an LZ4 block), or absent (raw bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    codec: Option<String>,
    /// Each record also ends with a cost (a two-objective search; NaN: not known). Absent
    /// (false) for a single objective, so those checkpoints read and write as before.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    costs: bool,
    data: String,
}

/// The codec this version writes.
const LZ4: &str = "lz4";

/// LZ4 expands at most 255-fold: a larger claimed size is damage, refused before allocating.
const LZ4_MAX_RATIO: usize = 255;

#[derive(Deserialize)]
#[serde(untagged)]
enum AnyForm {
    Packed(Packed),
    Plain(Vec<Individual>),
}

pub(super) fn serialize<S: Serializer>(
    population: &[Individual],
    serializer: S,
) -> Result<S::Ok, S::Error> {
    let genes = population.first().map_or(0, |i| i.genome.len());
    // NaN stands for "unknown", so a NaN fitness (the GA never keeps one) or genomes of
    // different lengths take the plain form.
    let regular = population.iter().all(|i| {
        i.genome.len() == genes
            && !i.fitness.is_some_and(f64::is_nan)
            && !i.cost.is_some_and(f64::is_nan)
    });
    if !regular {
        return population.serialize(serializer);
    }
    let costs = population.iter().any(|i| i.cost.is_some());
    let mut bytes = Vec::with_capacity(population.len() * (genes + 2) * 8);
    for individual in population {
        for value in &individual.genome {
            bytes.extend_from_slice(&value.to_le_bytes());
        }
        bytes.extend_from_slice(&individual.fitness.unwrap_or(f64::NAN).to_le_bytes());
        if costs {
            bytes.extend_from_slice(&individual.cost.unwrap_or(f64::NAN).to_le_bytes());
        }
    }
    Packed {
        genes,
        individuals: population.len(),
        costs,
        codec: Some(LZ4.to_string()),
        data: STANDARD.encode(lz4_flex::block::compress(&bytes)),
    }
    .serialize(serializer)
}

pub(super) fn deserialize<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Vec<Individual>, D::Error> {
    let packed = match AnyForm::deserialize(deserializer)? {
        AnyForm::Plain(population) => return Ok(population),
        AnyForm::Packed(packed) => packed,
    };
    let data = STANDARD
        .decode(packed.data.as_bytes())
        .map_err(|e| D::Error::custom(format!("population data is not base64: {e}")))?;
    let scores = if packed.costs { 2 } else { 1 };
    let record = packed
        .genes
        .checked_add(scores)
        .and_then(|n| n.checked_mul(8));
    let expected = record.and_then(|r| packed.individuals.checked_mul(r));
    let bytes = match packed.codec.as_deref() {
        None => data,
        Some(LZ4) => {
            let size = expected
                .filter(|&size| size <= data.len().saturating_mul(LZ4_MAX_RATIO).saturating_add(16))
                .ok_or_else(|| {
                    D::Error::custom(format!(
                        "population data of {} compressed bytes cannot hold {} individuals of {} genes",
                        data.len(),
                        packed.individuals,
                        packed.genes
                    ))
                })?;
            lz4_flex::block::decompress(&data, size)
                .map_err(|e| D::Error::custom(format!("population data is not LZ4: {e}")))?
        }
        Some(other) => {
            return Err(D::Error::custom(format!(
                "population data has an unknown codec {other:?}"
            )));
        }
    };
    let Some(record) = record.filter(|_| expected == Some(bytes.len())) else {
        return Err(D::Error::custom(format!(
            "population data holds {} bytes, not {} individuals of {} genes",
            bytes.len(),
            packed.individuals,
            packed.genes
        )));
    };
    let value = |chunk: &[u8]| {
        let mut word = [0; 8];
        word.copy_from_slice(chunk);
        f64::from_le_bytes(word)
    };
    Ok(bytes
        .chunks_exact(record)
        .map(|chunk| {
            let mut values: Vec<f64> = chunk.chunks_exact(8).map(value).collect();
            let cost = if packed.costs {
                values.pop().filter(|c| !c.is_nan())
            } else {
                None
            };
            let fitness = values.pop().filter(|f| !f.is_nan());
            Individual {
                genome: values,
                fitness,
                cost,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::super::Individual;

    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Holder {
        #[serde(with = "super")]
        population: Vec<Individual>,
    }

    fn population() -> Vec<Individual> {
        vec![
            Individual {
                genome: vec![0.1, -0.0, f64::MAX, 5e-324],
                fitness: Some(f64::NEG_INFINITY),
                cost: None,
            },
            Individual {
                genome: vec![1.0 / 3.0, 2.0, 3.0, 4.0],
                fitness: None,
                cost: None,
            },
        ]
    }

    #[test]
    fn packed_round_trip_is_bit_exact_and_reads_the_plain_form() {
        let holder = Holder {
            population: population(),
        };
        let json = serde_json::to_string(&holder).unwrap();
        assert!(json.contains("\"data\""), "{json}");
        let back: Holder = serde_json::from_str(&json).unwrap();
        let bits = |h: &Holder| -> Vec<Vec<u64>> {
            h.population
                .iter()
                .map(|i| i.genome.iter().map(|g| g.to_bits()).collect())
                .collect()
        };
        assert_eq!(bits(&back), bits(&holder));
        assert_eq!(back, holder);
        assert!(json.contains("\"codec\":\"lz4\""), "{json}");
        // The uncompressed packed form of older checkpoints still reads, bit for bit.
        let raw: Vec<u8> = holder
            .population
            .iter()
            .flat_map(|i| {
                let fitness = i.fitness.unwrap_or(f64::NAN);
                i.genome
                    .iter()
                    .chain([&fitness])
                    .flat_map(|v| v.to_le_bytes())
                    .collect::<Vec<_>>()
            })
            .collect();
        use base64::Engine as _;
        let uncompressed = format!(
            r#"{{"population":{{"genes":4,"individuals":2,"data":"{}"}}}}"#,
            base64::engine::general_purpose::STANDARD.encode(&raw)
        );
        let old: Holder = serde_json::from_str(&uncompressed).unwrap();
        assert_eq!(bits(&old), bits(&holder));
        // The plain form of older checkpoints still reads.
        let plain = r#"{"population":[{"genome":[0.5,1.5],"fitness":0.25},{"genome":[1.0,2.0],"fitness":null}]}"#;
        let old: Holder = serde_json::from_str(plain).unwrap();
        assert_eq!(old.population[0].fitness, Some(0.25));
        assert_eq!(old.population[1].fitness, None);
        // Damaged data is an error, not a panic.
        for bad in [
            r#"{"population":{"genes":2,"individuals":3,"data":"AAAA"}}"#,
            r#"{"population":{"genes":2,"individuals":1,"data":"!!"}}"#,
            r#"{"population":{"genes":2305843009213693951,"individuals":5,"data":""}}"#,
            r#"{"population":{"genes":18446744073709551615,"individuals":0,"data":""}}"#,
            // LZ4 damage: garbage, a size the data cannot hold, an unknown codec.
            r#"{"population":{"genes":2,"individuals":1,"codec":"lz4","data":"/////w=="}}"#,
            r#"{"population":{"genes":2,"individuals":100000000,"codec":"lz4","data":"AAAA"}}"#,
            r#"{"population":{"genes":2,"individuals":1,"codec":"zstd","data":"AAAA"}}"#,
        ] {
            assert!(serde_json::from_str::<Holder>(bad).is_err(), "{bad}");
        }
    }
}
