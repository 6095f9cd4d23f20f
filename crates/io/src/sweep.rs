//! The `[sweep]` / `[[sweep]]` tables of a scene: values of `dim`, `n_particles`,
//! `packing_fraction`, `alpha` (lists) and `trajectories` (a count per point) that expand the
//! scene's engine table into sweep points.
//!
//! Each table is one product: every combination of its lists, nested in the order `dim`,
//! `n_particles`, `packing_fraction` (the point), then `alpha` (the point's alpha list). A key
//! a product leaves out takes the engine table's value. `[[sweep]]` lists several products,
//! in file order. A point is one output folder, named by its values
//! ([`SweepPoint::name`]: `d2_N1000_phi0.1` for MD, `d3_N10000` for DSMC); the same folder
//! from two products is refused (list each point once). `trajectories` is not an axis: it is
//! how many trajectories each point of the product runs; raising it adds trajectories to
//! the points and keeps the earlier ones (their seeds derive from the point, not the count).

use haff_theory::Dim;
use toml::Value;

use crate::config::{format_number, AlphaList, SceneBody, Violation};

/// Largest number of sweep points a scene may expand into.
pub const MAX_SWEEP_POINTS: usize = 10_000;

/// One `[sweep]` product, as given (absent keys: the engine table's values).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepProduct {
    /// Dimensions (2 or 3).
    pub dim: Option<Vec<Dim>>,
    /// Particle numbers.
    pub n_particles: Option<Vec<usize>>,
    /// Packing fractions (MD only).
    pub packing_fraction: Option<Vec<f64>>,
    /// Restitution coefficients: the alpha list of each point.
    pub alpha: Option<Vec<f64>>,
    /// Trajectories per point (MD only).
    pub trajectories: Option<usize>,
}

/// The sweep of a scene: its products in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sweep {
    /// The products (`[sweep]` gives one).
    pub products: Vec<SweepProduct>,
}

/// The values that place one sweep point (the rest comes from the engine table).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// Index of the product it came from.
    pub product: usize,
    /// Dimension.
    pub dim: Dim,
    /// Number of particles (MD) or tagged particles (DSMC).
    pub n_particles: usize,
    /// Packing fraction (MD; `None` for DSMC).
    pub packing_fraction: Option<f64>,
    /// The point's alpha list.
    pub alpha: Vec<f64>,
    /// Trajectories (MD; `None` for DSMC).
    pub trajectories: Option<usize>,
}

impl SweepPoint {
    /// The point's output folder name: `d2_N1000_phi0.1` (MD) or `d3_N10000` (DSMC).
    pub fn name(&self) -> String {
        let mut name = format!("d{}_N{}", u32::from(self.dim), self.n_particles);
        if let Some(phi) = self.packing_fraction {
            name.push_str(&format!("_phi{}", format_number(phi)));
        }
        name
    }
}

const KEYS: [&str; 5] = [
    "dim",
    "n_particles",
    "packing_fraction",
    "alpha",
    "trajectories",
];

/// Reads the `sweep` value of a scene file (`[sweep]`: a table; `[[sweep]]`: an array of
/// tables) for an engine (`md` or `dsmc`); every problem is a violation naming its key.
pub fn parse_sweep(value: &Value, engine: &str) -> Result<Sweep, Vec<Violation>> {
    let mut violations = Vec::new();
    let mut reject = |key: String, value: String, allowed: &str| {
        violations.push(Violation {
            key,
            value,
            allowed: allowed.to_string(),
        })
    };
    let tables: Vec<(String, &toml::Table)> = match value {
        Value::Table(t) => vec![("sweep".to_string(), t)],
        Value::Array(items) => {
            let mut tables = Vec::new();
            for (i, item) in items.iter().enumerate() {
                match item {
                    Value::Table(t) => tables.push((format!("sweep[{i}]"), t)),
                    other => reject(
                        format!("sweep[{i}]"),
                        other.type_str().to_string(),
                        "a table ([[sweep]])",
                    ),
                }
            }
            if items.is_empty() {
                reject("sweep".into(), "[]".into(), "at least one [[sweep]] table");
            }
            tables
        }
        other => {
            reject(
                "sweep".into(),
                other.type_str().to_string(),
                "a [sweep] table or [[sweep]] tables",
            );
            Vec::new()
        }
    };
    let mut products = Vec::new();
    for (prefix, table) in tables {
        let mut product = SweepProduct::default();
        for (key, value) in table {
            let path = format!("{prefix}.{key}");
            match key.as_str() {
                "dim" => {
                    product.dim = list(
                        value,
                        &path,
                        &mut reject,
                        |v| match v {
                            Value::Integer(d) => {
                                u32::try_from(*d).ok().and_then(|d| Dim::new(d).ok())
                            }
                            _ => None,
                        },
                        "a list of dimensions, each 2 or 3",
                    );
                }
                "n_particles" => {
                    product.n_particles = list(
                        value,
                        &path,
                        &mut reject,
                        |v| match v {
                            Value::Integer(n) => usize::try_from(*n).ok(),
                            _ => None,
                        },
                        "a list of particle numbers (integers; the engine table's bounds apply)",
                    );
                }
                "packing_fraction" if engine == "md" => {
                    product.packing_fraction = list(
                        value,
                        &path,
                        &mut reject,
                        |v| match v {
                            Value::Float(x) => Some(*x),
                            Value::Integer(x) => Some(*x as f64),
                            _ => None,
                        },
                        "a list of packing fractions (numbers; the engine table's bounds apply)",
                    );
                }
                "alpha" => {
                    product.alpha = list(
                        value,
                        &path,
                        &mut reject,
                        |v| match v {
                            Value::Float(x) => Some(*x),
                            Value::Integer(x) => Some(*x as f64),
                            _ => None,
                        },
                        "a list of restitution coefficients in [0, 1]",
                    );
                }
                "trajectories" if engine == "md" => match value {
                    Value::Integer(n) if *n >= 1 => product.trajectories = Some(*n as usize),
                    other => reject(
                        path,
                        other.to_string(),
                        "an integer >= 1: trajectories per point (a count, not a list)",
                    ),
                },
                "packing_fraction" | "trajectories" => reject(
                    path,
                    value.to_string(),
                    "no such key in a DSMC sweep (DSMC sweeps dim, n_particles and alpha)",
                ),
                _ => reject(
                    path,
                    value.to_string(),
                    &format!("one of the sweep keys {}", KEYS.join(", ")),
                ),
            }
        }
        products.push(product);
    }
    if violations.is_empty() {
        Ok(Sweep { products })
    } else {
        Err(violations)
    }
}

/// A non-empty list whose items `item` accepts, or a violation.
fn list<T>(
    value: &Value,
    path: &str,
    reject: &mut impl FnMut(String, String, &str),
    item: impl Fn(&Value) -> Option<T>,
    allowed: &str,
) -> Option<Vec<T>> {
    let Value::Array(items) = value else {
        reject(path.to_string(), value.to_string(), allowed);
        return None;
    };
    if items.is_empty() {
        reject(
            path.to_string(),
            "[]".to_string(),
            &format!("{allowed} (at least one)"),
        );
        return None;
    }
    let mut out = Vec::with_capacity(items.len());
    for (i, v) in items.iter().enumerate() {
        match item(v) {
            Some(x) => out.push(x),
            None => {
                reject(format!("{path}[{i}]"), v.to_string(), allowed);
                return None;
            }
        }
    }
    Some(out)
}

impl Sweep {
    /// Every point, products in file order, each product nested `dim`, `n_particles`,
    /// `packing_fraction`; a product's absent keys take `base`'s values (the engine table's,
    /// as a point: its `product` is not used). Refuses more than [`MAX_SWEEP_POINTS`] points and a point folder
    /// that two products both give.
    pub fn points(&self, base: &SweepPoint) -> Result<Vec<SweepPoint>, Vec<Violation>> {
        let mut points: Vec<SweepPoint> = Vec::new();
        let mut violations = Vec::new();
        let mut total = 0usize;
        for (index, p) in self.products.iter().enumerate() {
            let dims = p.dim.clone().unwrap_or_else(|| vec![base.dim]);
            let ns = p
                .n_particles
                .clone()
                .unwrap_or_else(|| vec![base.n_particles]);
            let phis: Vec<Option<f64>> = match (&p.packing_fraction, base.packing_fraction) {
                (Some(list), _) => list.iter().map(|&x| Some(x)).collect(),
                (None, phi) => vec![phi],
            };
            total = total.saturating_add(
                dims.len()
                    .saturating_mul(ns.len())
                    .saturating_mul(phis.len()),
            );
            if total > MAX_SWEEP_POINTS {
                violations.push(Violation {
                    key: if self.products.len() == 1 {
                        "sweep".to_string()
                    } else {
                        format!("sweep[{index}]")
                    },
                    value: format!("{total} points so far"),
                    allowed: format!("at most {MAX_SWEEP_POINTS} sweep points in all"),
                });
                return Err(violations);
            }
            for &dim in &dims {
                for &n in &ns {
                    for &phi in &phis {
                        let point = SweepPoint {
                            product: index,
                            dim,
                            n_particles: n,
                            packing_fraction: phi,
                            alpha: p.alpha.clone().unwrap_or_else(|| base.alpha.clone()),
                            trajectories: p.trajectories.or(base.trajectories),
                        };
                        let name = point.name();
                        if let Some(earlier) = points.iter().find(|q| q.name() == name) {
                            violations.push(Violation {
                                key: format!("sweep[{index}]"),
                                value: format!(
                                    "point {name}, also given by sweep[{}]",
                                    earlier.product
                                ),
                                allowed: "each point (dim, n_particles, packing_fraction) in \
                                          one product: list its alphas there"
                                    .to_string(),
                            });
                            continue;
                        }
                        points.push(point);
                    }
                }
            }
        }
        if violations.is_empty() {
            Ok(points)
        } else {
            Err(violations)
        }
    }
}

/// The engine table of `body` with the point's values.
pub fn apply_point(body: &SceneBody, point: &SweepPoint) -> SceneBody {
    match body {
        SceneBody::Md(md) => {
            let mut md = md.clone();
            md.dim = point.dim;
            md.n_particles = point.n_particles;
            if let Some(phi) = point.packing_fraction {
                md.packing_fraction = phi;
            }
            md.alpha = AlphaList(point.alpha.clone());
            if let Some(t) = point.trajectories {
                md.trajectories = t;
            }
            SceneBody::Md(md)
        }
        SceneBody::Dsmc(dsmc) => {
            let mut dsmc = dsmc.clone();
            dsmc.dim = point.dim;
            dsmc.n_particles = point.n_particles;
            dsmc.alpha = AlphaList(point.alpha.clone());
            SceneBody::Dsmc(dsmc)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str, engine: &str) -> Result<Sweep, Vec<Violation>> {
        let table: toml::Table = text.parse().expect("toml");
        parse_sweep(table.get("sweep").expect("sweep"), engine)
    }

    fn base() -> SweepPoint {
        SweepPoint {
            product: 0,
            dim: Dim::Two,
            n_particles: 500,
            packing_fraction: Some(0.1),
            alpha: vec![0.9],
            trajectories: Some(4),
        }
    }

    #[test]
    fn a_product_expands_in_order_with_base_values() {
        let s = sweep(
            "[sweep]\npacking_fraction = [0.01, 0.2]\ndim = [2, 3]\nalpha = [0.5, 1]\n",
            "md",
        )
        .expect("valid");
        let points = s.points(&base()).expect("points");
        let names: Vec<String> = points.iter().map(SweepPoint::name).collect();
        assert_eq!(
            names,
            [
                "d2_N500_phi0.01",
                "d2_N500_phi0.2",
                "d3_N500_phi0.01",
                "d3_N500_phi0.2"
            ]
        );
        assert!(points.iter().all(|p| p.alpha == [0.5, 1.0]));
        assert!(points.iter().all(|p| p.trajectories == Some(4)));
    }

    #[test]
    fn several_products_and_their_trajectories() {
        let s = sweep(
            "[[sweep]]\ndim = [2]\ntrajectories = 7\n[[sweep]]\ndim = [3]\nn_particles = [100, 200]\n",
            "md",
        )
        .expect("valid");
        let points = s.points(&base()).expect("points");
        assert_eq!(points.len(), 3);
        assert_eq!(points[0].trajectories, Some(7));
        assert_eq!(points[2].name(), "d3_N200_phi0.1");
        assert_eq!(points[2].trajectories, Some(4));
    }

    #[test]
    fn the_same_point_twice_is_refused() {
        let s = sweep("[[sweep]]\nalpha = [0.5]\n[[sweep]]\nalpha = [0.7]\n", "md").expect("valid");
        let err = s.points(&base()).expect_err("duplicate");
        assert_eq!(err[0].key, "sweep[1]");
        assert!(err[0].value.contains("d2_N500_phi0.1"), "{:?}", err[0]);
    }

    #[test]
    fn bad_values_name_their_key() {
        for (text, key) in [
            ("[sweep]\ndim = [2, 4]\n", "sweep.dim[1]"),
            ("[sweep]\nalpha = []\n", "sweep.alpha"),
            ("[sweep]\nalpha = 0.5\n", "sweep.alpha"),
            ("[sweep]\ntrajectories = [3]\n", "sweep.trajectories"),
            ("[sweep]\ntrajectories = 0\n", "sweep.trajectories"),
            ("[sweep]\ntemperature = [1]\n", "sweep.temperature"),
            ("[[sweep]]\nn_particles = [-3]\n", "sweep[0].n_particles[0]"),
        ] {
            let err = sweep(text, "md").expect_err(text);
            assert_eq!(err[0].key, key, "{text}: {err:?}");
        }
        let err = sweep("[sweep]\npacking_fraction = [0.1]\n", "dsmc").expect_err("dsmc");
        assert_eq!(err[0].key, "sweep.packing_fraction");
    }

    #[test]
    fn too_many_points_are_refused() {
        let many: Vec<String> = (1..=101).map(|i| format!("{}", i as f64 * 1e-3)).collect();
        let text = format!(
            "[sweep]\npacking_fraction = [{}]\nn_particles = [{}]\n",
            many.join(", "),
            (1..=100)
                .map(|i| (1000 + i).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let err = sweep(&text, "md")
            .expect("valid")
            .points(&base())
            .expect_err("too many");
        assert!(err[0].allowed.contains("10000"), "{err:?}");
    }
}
