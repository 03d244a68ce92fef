//! The impact instants every impact figure marks (t₁, t₂, t₃, the entry into the post-impact
//! mode, τ): one definition, one set of colours and labels.

use super::canvas::{LegendEntry, Panel};
use super::data::{RunData, ARMS};
use super::palette::GREY;
use plotters::style::RGBColor;

const T1_RED: RGBColor = RGBColor(214, 39, 40);

const T2_ORANGE: RGBColor = RGBColor(200, 110, 0);

const T3_PURPLE: RGBColor = RGBColor(130, 40, 160);

const POST_GREEN: RGBColor = RGBColor(30, 120, 30);

const T3S_PURPLE: RGBColor = RGBColor(200, 0, 160);

/// How long both pads must keep at least three force-carrying points for full contact to count
/// as sustained (s).
pub const SUSTAINED_CONTACT: f64 = 0.05;

/// The impact instants of a run: t₁ the first impact (first contact of either pad), t₂ the
/// other pad's first contact (t₁ + `impact_spread`, when it is later), t₃ the first full
/// surface contact on both pads (`t_full_contact`, the metric), t₃* the full contact that lasts
/// (see [`sustained_full_contact`]) when it comes later than t₃, and the controller's entry into
/// the post-impact mode.
pub struct ImpactTimes {
    pub t1: Option<f64>,
    pub t2: Option<f64>,
    pub t3: Option<f64>,
    pub post: Option<f64>,
    /// t₃*: when later than t₃ by more than 0.5 ms.
    pub t3_sustained: Option<f64>,
}

impl ImpactTimes {
    pub fn of(r: &RunData) -> ImpactTimes {
        let t1 = r.t_first_impact;
        let t2 = match (t1, r.number("impact_spread")) {
            (Some(t), Some(s)) if s > 5e-4 => Some(t + s),
            _ => None,
        };
        let t3 = r.number("t_full_contact");
        let t3_sustained = t3
            .and_then(|t3| Some((t3, sustained_full_contact(r, t3)?)))
            .filter(|(t3, ts)| ts - t3 > 5e-4)
            .map(|x| x.1);
        ImpactTimes {
            t1,
            t2,
            t3,
            post: r.number("t_enter_post"),
            t3_sustained,
        }
    }

    /// Only the first impact (t₁).
    pub fn first_impact(t1: Option<f64>) -> ImpactTimes {
        ImpactTimes {
            t1,
            t2: None,
            t3: None,
            post: None,
            t3_sustained: None,
        }
    }

    /// The markers `(t, label, colour)` with τ; markers within 0.5 ms share one line and a
    /// joined label (`t₃, post`).
    pub fn markers(&self, tau: f64) -> Vec<(f64, String, RGBColor)> {
        let mut m: Vec<(f64, String, RGBColor)> = Vec::new();
        let all = [
            (self.t1, "t₁", T1_RED),
            (self.t2, "t₂", T2_ORANGE),
            (self.t3, "t₃", T3_PURPLE),
            (self.t3_sustained, "t₃*", T3S_PURPLE),
            (self.post, "post", POST_GREEN),
            (Some(tau), "τ", GREY),
        ];
        for (t, label, color) in all {
            let Some(t) = t else { continue };
            match m.iter_mut().find(|x| (x.0 - t).abs() < 5e-4) {
                Some(x) => x.1.push_str(&format!(", {label}")),
                None => m.push((t, label.to_string(), color)),
            }
        }
        m
    }

    /// The legend entries of the markers these times draw (t₃* only when there is one).
    pub fn legend_of(&self) -> Vec<LegendEntry> {
        let mut l = Self::legend();
        if self.t3_sustained.is_some() {
            l.insert(
                3,
                LegendEntry::dashed(
                    "t₃* full contact sustained (both pads ≥ 3 points for 50 ms)",
                    T3S_PURPLE,
                ),
            );
        }
        l
    }

    /// The legend entries of [`ImpactTimes::markers`] (without t₃*).
    pub fn legend() -> Vec<LegendEntry> {
        vec![
            LegendEntry::dashed("t₁ first impact", T1_RED),
            LegendEntry::dashed("t₂ other pad's first impact", T2_ORANGE),
            LegendEntry::dashed("t₃ first full contact", T3_PURPLE),
            LegendEntry::dashed("post-impact mode entered", POST_GREEN),
            LegendEntry::dashed("τ nominal impact", GREY),
        ]
    }
}

/// Adds the impact markers of a run to a panel.
pub fn with_impact_markers(mut p: Panel, times: &ImpactTimes, tau: f64) -> Panel {
    for (t, label, color) in times.markers(tau) {
        p = p.vline(t, &format!(" {label}"), color);
    }
    p
}

/// The nominal impact time τ as a marker line.
pub fn tau_line(p: Panel, tau: f64) -> Panel {
    p.vline(tau, " τ", GREY)
}

/// The first instant from `t3` on from which both pads keep at least three force-carrying
/// contact points (the trace's `<arm>_contact_points`) for [`SUSTAINED_CONTACT`], or to the end
/// of the trace if it ends sooner (at least 10 ms); `None` when the trace lacks the columns or
/// the contact never lasts.
pub fn sustained_full_contact(r: &RunData, t3: f64) -> Option<f64> {
    let t = r.t()?;
    let pts: Vec<Vec<f64>> = ARMS
        .iter()
        .map(|(arm, _)| r.trace().f64(&format!("{arm}_contact_points")))
        .collect::<Option<_>>()?;
    let full = |k: usize| pts.iter().all(|p| p[k] >= 3.0);
    let end = *t.last()?;
    let mut start: Option<usize> = None;
    for k in 0..t.len() {
        if t[k] < t3 - 1e-9 {
            continue;
        }
        if !full(k) {
            start = None;
            continue;
        }
        let s = *start.get_or_insert(k);
        if t[k] - t[s] >= SUSTAINED_CONTACT - 1e-9 {
            return Some(t[s]);
        }
    }
    start.filter(|&s| end - t[s] >= 0.01).map(|s| t[s])
}
