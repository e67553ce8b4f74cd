//! The optimiser of a request: the `ga` object or the `optimiser` object (at most one sets
//! the GA), each kind's settings over its defaults, validated with the field named.

use super::SpecError;
use super::request::{GaRequest, OptimiserKind, OptimiserRequest};
use crate::ga::{CmaesSettings, DeSettings, GaSettings, MapElitesSettings, OptimiserSettings};
use crate::problem::Problem;

/// The optimiser of `ga` and `optimiser` (at most one of them may set the GA's settings).
pub(super) fn resolve_optimiser(
    ga: Option<&GaRequest>,
    optimiser: Option<&OptimiserRequest>,
    problem: &Problem,
) -> Result<OptimiserSettings, SpecError> {
    let Some(request) = optimiser else {
        return resolve_ga(ga.unwrap_or(&GaRequest::default()), problem, "ga")
            .map(OptimiserSettings::Ga);
    };
    if ga.is_some() {
        let message = match request.kind {
            OptimiserKind::Ga => {
                "give the GA's settings once: in ga or in optimiser, not both".to_string()
            }
            other => format!(
                "GA settings do not apply to optimiser.kind = {}: drop ga",
                other.as_str()
            ),
        };
        return Err(SpecError::new("ga", message));
    }
    if let Some(field) = request.foreign_fields().first() {
        return Err(SpecError::new(
            format!("optimiser.{field}"),
            format!(
                "is not a setting of optimiser.kind = {}",
                request.kind.as_str()
            ),
        ));
    }
    let prefixed =
        |e: crate::ga::SettingsError| SpecError::new(format!("optimiser.{}", e.field), e.message);
    let settings = match request.kind {
        OptimiserKind::Ga => {
            let ga = GaRequest {
                population: request.population,
                generations: request.generations,
                elite: request.elite,
                p_c1: request.p_c1,
                p_c2: request.p_c2,
                p_m1: request.p_m1,
                p_m2: request.p_m2,
                gamma_min: request.gamma_min,
                sigma_scale: request.sigma_scale,
                sigma_shrink: request.sigma_shrink,
            };
            return resolve_ga(&ga, problem, "optimiser").map(OptimiserSettings::Ga);
        }
        OptimiserKind::De => {
            let defaults = DeSettings::default();
            OptimiserSettings::De(DeSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                f: request.f.unwrap_or(defaults.f),
                cr: request.cr.unwrap_or(defaults.cr),
                strategy: request.strategy.unwrap_or(defaults.strategy),
            })
        }
        OptimiserKind::Cmaes => {
            let defaults = CmaesSettings::default();
            OptimiserSettings::Cmaes(CmaesSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                sigma0: request.sigma0.unwrap_or(defaults.sigma0),
                restarts: request.restarts.unwrap_or(defaults.restarts),
            })
        }
        OptimiserKind::MapElites => {
            let defaults = MapElitesSettings::for_genes(problem.bounds().len());
            OptimiserSettings::MapElites(MapElitesSettings {
                population: request.population.unwrap_or(defaults.population),
                generations: request.generations.unwrap_or(defaults.generations),
                bins: request.bins.unwrap_or(defaults.bins),
                f: request.f.unwrap_or(defaults.f),
                cr: request.cr.unwrap_or(defaults.cr),
                refine: request.refine.unwrap_or(defaults.refine),
                tournament: request.tournament.unwrap_or(defaults.tournament),
            })
        }
    };
    settings.validate().map_err(prefixed)?;
    Ok(settings)
}

fn resolve_ga(
    request: &GaRequest,
    problem: &Problem,
    prefix: &str,
) -> Result<GaSettings, SpecError> {
    let defaults = GaSettings::paper(problem.bounds().len());
    let settings = GaSettings {
        population: request.population.unwrap_or(defaults.population),
        generations: request.generations.unwrap_or(defaults.generations),
        elite: request.elite.unwrap_or(defaults.elite),
        p_c1: request.p_c1.unwrap_or(defaults.p_c1),
        p_c2: request.p_c2.unwrap_or(defaults.p_c2),
        p_m1: request.p_m1.unwrap_or(defaults.p_m1),
        p_m2: request.p_m2.unwrap_or(defaults.p_m2),
        gamma_min: request.gamma_min.unwrap_or(defaults.gamma_min),
        sigma_scale: request.sigma_scale.unwrap_or(defaults.sigma_scale),
        sigma_shrink: request.sigma_shrink.unwrap_or(defaults.sigma_shrink),
    };
    settings
        .validate()
        .map_err(|e| SpecError::new(format!("{prefix}.{}", e.field), e.message))?;
    Ok(settings)
}
