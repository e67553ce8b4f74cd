//! The problem of a request: the preset's fields under the user's, every gene's setting
//! (given, or the robot's default) checked against the physical limits of its parameter.

use super::request::{GeneRequest, ProblemRequest};
use super::{
    HIP_CURRENT_RANGE, KNEE_CURRENT_RANGE, MAX_GEAR, MAX_STEPS, MAX_STIFFNESS, SpecError,
    TIME_RANGE, Y_B0_RANGE,
};
use crate::model::{self, Robot, params};
use crate::problem::{Gene, Objective, Param, Problem, Setting};

/// The default y_b0 range of a robot: from 0.01 m (or the lowest start at which the leg is
/// not collapsed, if higher) to the highest multiple of 0.1 mm below full extension
/// (l_t + l_s)(1 − 10⁻⁴): [0.01, 0.2793] m on the prototype.
pub fn y_b0_range(robot: &Robot) -> [f64; 2] {
    let total = robot.leg_length();
    let top = ((total * params::C_EXTENDED * 1e4).ceil() - 1.0) / 1e4;
    let collapsed = (robot.l_t - robot.l_s).abs() + params::C_COLLAPSE * total;
    let bottom = (((collapsed * 1e4).floor() + 1.0) / 1e4).max(Y_B0_RANGE[0]);
    if bottom < top {
        [bottom, top]
    } else {
        // A leg too short for 0.1 mm steps: the valid interval's middle half.
        let span = total * params::C_EXTENDED - collapsed;
        [collapsed + span / 4.0, collapsed + 3.0 * span / 4.0]
    }
}

/// The default setting of a parameter in an explicit spec; `hip` is the hip motor whose
/// currents a profile commands.
fn default_setting(param: Param, robot: &Robot, hip: &model::Motor) -> Setting {
    let free = |[lo, hi]: [f64; 2]| Setting::Free { lo, hi };
    let knee = robot.knee_motor.i_max;
    let time_hi = TIME_RANGE[1].min(robot.t_max);
    match param {
        Param::YB0 => free(y_b0_range(robot)),
        Param::XF0 => Setting::Fixed(0.0),
        Param::HipCurrent(_) => free([
            -hip.i_max,
            HIP_CURRENT_RANGE[1] * hip.i_max / -HIP_CURRENT_RANGE[0],
        ]),
        Param::KneeCurrent(_) => free([KNEE_CURRENT_RANGE[0] * knee / KNEE_CURRENT_RANGE[1], knee]),
        Param::HipTime(_) | Param::KneeTime(_) => free([TIME_RANGE[0].min(time_hi / 2.0), time_hi]),
        Param::Rho => Setting::Fixed(0.0),
        Param::NH => Setting::Fixed(params::N_H_PROTOTYPE),
        Param::NK => Setting::Fixed(params::N_K_PROTOTYPE),
        Param::KT => Setting::Fixed(0.0),
        Param::KS => Setting::Fixed(params::K_S_PROTOTYPE),
    }
}

pub(super) fn resolve_problem(
    base: &ProblemRequest,
    user: &ProblemRequest,
    robot: Robot,
) -> Result<Problem, SpecError> {
    let steps = |field: &str, value: Option<u8>| -> Result<u8, SpecError> {
        let value = value.unwrap_or(0);
        if value > MAX_STEPS {
            return Err(SpecError::new(
                format!("problem.{field}"),
                format!("must be between 0 and {MAX_STEPS}, got {value}"),
            ));
        }
        Ok(value)
    };
    let hip_steps = steps("hip_steps", user.hip_steps.or(base.hip_steps))?;
    let knee_steps = steps("knee_steps", user.knee_steps.or(base.knee_steps))?;
    let full_current = user.full_current.or(base.full_current).unwrap_or(false);
    if full_current && (hip_steps > 0 || knee_steps > 0) {
        return Err(SpecError::new(
            "problem.full_current",
            "a full-current problem has no profile: hip_steps and knee_steps must be 0",
        ));
    }
    let params = Param::all(hip_steps, knee_steps, full_current);

    // Merge the gene maps (user over preset) and check every key names a parameter.
    let mut requested = base.genes.clone();
    requested.extend(user.genes.iter().map(|(k, v)| (k.clone(), *v)));
    for key in requested.keys() {
        let known = params
            .iter()
            .any(|p| p.name() == *key || p.group() == Some(key.as_str()));
        if !known {
            let hint = if full_current && (key.starts_with("i_") || key.starts_with("t_")) {
                " (a full-current problem has no current profile)".to_string()
            } else {
                format!(
                    " (with hip_steps = {hip_steps} and knee_steps = {knee_steps}, the genes are: {})",
                    params
                        .iter()
                        .map(Param::name)
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            return Err(SpecError::new(
                format!("problem.genes.{key}"),
                format!("unknown gene{hint}"),
            ));
        }
    }

    let rho_request = requested.get("rho").copied();
    let rho_may_be_one = match rho_request {
        Some(GeneRequest::Fixed(v)) => v == 1.0,
        Some(GeneRequest::Range(_)) => true,
        None => false,
    };
    let rho_may_be_zero = !matches!(rho_request, Some(GeneRequest::Fixed(v)) if v == 1.0);
    // The hip motor a profile drives: the rigid hip's unless ρ is fixed at 1; its currents
    // are bounded by the larger I_max of the motors ρ allows.
    let hip_motor = robot.hip(u8::from(!rho_may_be_zero));
    let hip_limit = match (rho_may_be_zero, rho_may_be_one) {
        (true, true) => robot.hip_motor.i_max.max(robot.hip_sea_motor.i_max),
        _ => hip_motor.i_max,
    };
    let bounds = Bounds {
        robot: &robot,
        hip_limit,
        rho_may_be_one,
        rho_may_be_zero,
    };
    let mut genes = Vec::with_capacity(params.len());
    for param in params {
        let name = param.name();
        let request = requested
            .get(&name)
            .or_else(|| param.group().and_then(|g| requested.get(g)))
            .copied();
        let field = match (requested.contains_key(&name), param.group()) {
            (false, Some(group)) if requested.contains_key(group) => {
                format!("problem.genes.{group}")
            }
            _ => format!("problem.genes.{name}"),
        };
        let setting = match request {
            None => default_setting(param, &robot, &hip_motor),
            Some(GeneRequest::Fixed(value)) => Setting::Fixed(value),
            Some(GeneRequest::Range([lo, hi])) => Setting::Free { lo, hi },
        };
        check_setting(param, setting, &bounds, &field)?;
        genes.push(Gene { param, setting });
    }
    if rho_may_be_one {
        let k_t = genes
            .iter()
            .find(|g| g.param == Param::KT)
            .map(|g| g.setting);
        if let Some(Setting::Fixed(value)) = k_t
            && value <= 0.0
        {
            return Err(SpecError::new(
                "problem.genes.K_t",
                "a hip SEA (rho may be 1) needs K_t > 0: give K_t a range or a fixed value > 0",
            ));
        }
    }
    if !genes
        .iter()
        .any(|g| matches!(g.setting, Setting::Free { .. }))
    {
        return Err(SpecError::new(
            "problem.genes",
            "nothing to search: every gene is fixed",
        ));
    }
    Ok(Problem {
        kind: user.kind.or(base.kind).unwrap_or_default(),
        hip_steps,
        knee_steps,
        full_current,
        genes,
        enforce_slip: user.enforce_slip.or(base.enforce_slip).unwrap_or(false),
        model: user.model.or(base.model).unwrap_or_default(),
        robot,
        objective: Objective::Height,
    })
}

/// What bounds a gene: the robot, and which hip the problem may have.
struct Bounds<'a> {
    robot: &'a Robot,
    /// The largest |i_h| a hip motor ρ allows can take, A.
    hip_limit: f64,
    rho_may_be_one: bool,
    rho_may_be_zero: bool,
}

/// The extremes of a gene's setting: (lowest, highest).
fn span(genes: &[Gene], param: Param) -> Option<(f64, f64)> {
    genes
        .iter()
        .find(|g| g.param == param)
        .map(|g| match g.setting {
            Setting::Fixed(v) => (v, v),
            Setting::Free { lo, hi } => (lo, hi),
        })
}

impl Problem {
    /// What makes this problem pointless though well-formed — rules across the robot and the
    /// gene ranges (as `model::Scope::Leg` is across a genome's fields): an SEA that no genome
    /// of the problem can simulate, because even the softest spring with the highest gear
    /// ratio oscillates too fast for the robot's Δt (`model::MAX_OSCILLATION_STEP`). Every
    /// such genome scores 0; the job view lists these so that the submitter sees why.
    pub fn warnings(&self) -> Vec<String> {
        let robot = &self.robot;
        let rho_may_be_one = span(&self.genes, Param::Rho).is_some_and(|(_, hi)| hi >= 1.0);
        let mut joints = vec![(Param::KS, Param::NK, "knee", robot.knee_motor.inertia)];
        if rho_may_be_one {
            joints.push((Param::KT, Param::NH, "hip", robot.hip_sea_motor.inertia));
        }
        let mut warnings = Vec::new();
        for (spring, ratio, joint, inertia) in joints {
            let (Some((softest, _)), Some((_, highest))) =
                (span(&self.genes, spring), span(&self.genes, ratio))
            else {
                continue;
            };
            let step = model::oscillation_step(softest, highest, inertia, robot.dt);
            if step.is_nan() || step > model::MAX_OSCILLATION_STEP {
                warnings.push(format!(
                    "problem.genes.{}: the {joint} SEA is too stiff for robot.dt = {} s: even {} = \
                     {softest} N·m/rad with {} = {highest} gives ω·Δt = {step:.3} > {}, so every \
                     genome{} scores 0 (lower the stiffness, raise the gear ratio, or a smaller \
                     robot.dt)",
                    spring.name(),
                    robot.dt,
                    spring.name(),
                    ratio.name(),
                    model::MAX_OSCILLATION_STEP,
                    if joint == "hip" { " with rho = 1" } else { "" },
                ));
            }
        }
        warnings
    }
}

/// The physical limits of each parameter: (lowest, highest, whether the ends are allowed,
/// the rule in words).
fn limits(param: Param, bounds: &Bounds) -> (f64, f64, bool, String) {
    let robot = bounds.robot;
    let total = robot.leg_length();
    match param {
        Param::YB0 => (
            0.0,
            total,
            false,
            format!("the hip height must lie in (0, l_t + l_s = {total}) m"),
        ),
        Param::XF0 => (
            -total,
            total,
            false,
            format!(
                "the foot offset must lie in (−(l_t + l_s), l_t + l_s) = (−{total}, {total}) m"
            ),
        ),
        Param::HipCurrent(_) => {
            let limit = bounds.hip_limit;
            let which = match (bounds.rho_may_be_zero, bounds.rho_may_be_one) {
                (true, true) => "the larger of robot.hip_motor and robot.hip_sea_motor",
                (false, _) => "robot.hip_sea_motor (rho = 1)",
                (true, false) => "robot.hip_motor (rigid hip)",
            };
            (
                -limit,
                limit,
                true,
                format!("|i_h| must not exceed I_max = {limit} A of {which}"),
            )
        }
        Param::KneeCurrent(_) => {
            let limit = robot.knee_motor.i_max;
            (
                -limit,
                limit,
                true,
                format!("|i_k| must not exceed I_max = {limit} A of robot.knee_motor"),
            )
        }
        Param::HipTime(_) | Param::KneeTime(_) => (
            0.0,
            robot.t_max,
            true,
            format!("time stamps must lie in [0, t_max = {}] s", robot.t_max),
        ),
        Param::Rho => (0.0, 1.0, true, "rho is 0 (rigid hip) or 1 (hip SEA)".into()),
        Param::NH | Param::NK => (
            0.0,
            MAX_GEAR,
            false,
            "gear ratios must lie in (0, 10000]".into(),
        ),
        Param::KT => (
            0.0,
            MAX_STIFFNESS,
            true,
            "K_t must lie in [0, 100000] N·m/rad (> 0 when free)".into(),
        ),
        Param::KS => (
            0.0,
            MAX_STIFFNESS,
            false,
            "K_s must lie in (0, 100000] N·m/rad".into(),
        ),
    }
}

fn check_setting(
    param: Param,
    setting: Setting,
    bounds: &Bounds,
    field: &str,
) -> Result<(), SpecError> {
    let (low, high, closed, rule) = limits(param, bounds);
    let inside = |v: f64| {
        if closed {
            v >= low && v <= high
        } else {
            v > low
                && (v < high || (v == high && matches!(param, Param::NH | Param::NK | Param::KS)))
        }
    };
    match setting {
        Setting::Fixed(value) => {
            if !value.is_finite() {
                return Err(SpecError::new(
                    field,
                    format!("must be a finite number, got {value}"),
                ));
            }
            if param == Param::Rho && value != 0.0 && value != 1.0 {
                return Err(SpecError::new(field, format!("{rule}, got {value}")));
            }
            if !inside(value) {
                return Err(SpecError::new(field, format!("{rule}, got {value}")));
            }
        }
        Setting::Free { lo, hi } => {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(SpecError::new(
                    field,
                    format!("range ends must be finite numbers, got [{lo}, {hi}]"),
                ));
            }
            if lo >= hi {
                return Err(SpecError::new(
                    field,
                    format!(
                        "range [{lo}, {hi}] is empty or inverted: need lo < hi (use {{\"fixed\": value}} to hold a gene)"
                    ),
                ));
            }
            if param == Param::Rho && (lo != 0.0 || hi != 1.0) {
                return Err(SpecError::new(
                    field,
                    format!("a free rho has the range [0, 1], got [{lo}, {hi}]"),
                ));
            }
            if param == Param::KT && lo <= 0.0 {
                return Err(SpecError::new(
                    field,
                    format!("a free K_t needs lo > 0, got [{lo}, {hi}]"),
                ));
            }
            if !(inside(lo) && inside(hi)) {
                return Err(SpecError::new(field, format!("{rule}, got [{lo}, {hi}]")));
            }
        }
    }
    Ok(())
}
