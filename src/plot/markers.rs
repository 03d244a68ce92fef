//! The impact instants every impact figure marks (t₁, t₂, t₃, the entry into the post-impact
//! mode, τ): one definition, one set of colours and labels.

use super::canvas::{LegendEntry, Panel};
use super::data::RunData;
use super::palette::GREY;
use plotters::style::RGBColor;

const T1_RED: RGBColor = RGBColor(214, 39, 40);

const T2_ORANGE: RGBColor = RGBColor(200, 110, 0);

const T3_PURPLE: RGBColor = RGBColor(130, 40, 160);

const POST_GREEN: RGBColor = RGBColor(30, 120, 30);

/// The impact instants of a run: t₁ the first impact (first contact of either pad), t₂ the
/// other pad's first contact (t₁ + `impact_spread`, when it is later), t₃ full surface contact
/// on both pads (`t_full_contact`), and the controller's entry into the post-impact mode.
pub struct ImpactTimes {
    pub t1: Option<f64>,
    pub t2: Option<f64>,
    pub t3: Option<f64>,
    pub post: Option<f64>,
}

impl ImpactTimes {
    pub fn of(r: &RunData) -> ImpactTimes {
        let t1 = r.t_first_impact;
        let t2 = match (t1, r.number("impact_spread")) {
            (Some(t), Some(s)) if s > 5e-4 => Some(t + s),
            _ => None,
        };
        ImpactTimes {
            t1,
            t2,
            t3: r.number("t_full_contact"),
            post: r.number("t_enter_post"),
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

    /// The legend entries of [`ImpactTimes::markers`].
    pub fn legend() -> Vec<LegendEntry> {
        vec![
            LegendEntry::dashed("t₁ first impact", T1_RED),
            LegendEntry::dashed("t₂ other pad's first impact", T2_ORANGE),
            LegendEntry::dashed("t₃ full contact", T3_PURPLE),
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
