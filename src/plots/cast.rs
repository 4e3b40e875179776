//! Who is drawn, and in which colour: up to ten agents each get their own colour and legend
//! line; beyond ten, agents are grouped by swarm and by role at the start (leader, sub-leaders
//! that relay to followers of their own in a tree, followers), each swarm in its own hue and each
//! role in its own shade, one legend line per group.

use plotters::style::RGBColor;

use super::legend::{LegendEntry, Swatch};
use crate::formation::slots;
use crate::scenario::Scenario;

/// Most agents drawn one colour each; more are drawn by group.
pub const INDIVIDUAL_MAX: usize = 10;

/// Ten colours, one per agent (matplotlib's `tab10`).
const TAB10: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour `k` of `n` series: `tab10` up to ten, beyond that a dark-to-light blue ramp in
/// order (series that are ordered, like agent ids or a count A, stay readable as a ramp).
pub fn series_colour(k: usize, n: usize) -> RGBColor {
    if n <= TAB10.len() {
        return TAB10[k % TAB10.len()];
    }
    let f = k as f64 / (n - 1).max(1) as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    RGBColor(mix(8, 158), mix(48, 202), mix(107, 225))
}

/// Per swarm: leader (dark), sub-leaders (mid), followers (light). Swarms past the fifth reuse
/// these hues in order (their legend lines still name them).
const SWARM_SHADES: [[RGBColor; 3]; 5] = [
    [RGBColor(8, 48, 107), RGBColor(33, 113, 181), RGBColor(107, 174, 214)],
    [RGBColor(103, 0, 13), RGBColor(203, 24, 29), RGBColor(251, 106, 74)],
    [RGBColor(0, 68, 27), RGBColor(35, 139, 69), RGBColor(116, 196, 118)],
    [RGBColor(63, 0, 125), RGBColor(106, 81, 163), RGBColor(158, 154, 200)],
    [RGBColor(127, 39, 4), RGBColor(217, 72, 1), RGBColor(253, 141, 60)],
];

/// An agent's role at the start of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum StartRole {
    Leader,
    /// A follower with followers of its own (a tree's inner node).
    SubLeader,
    Follower,
}

impl StartRole {
    fn plural(self) -> &'static str {
        match self {
            StartRole::Leader => "leader",
            StartRole::SubLeader => "sub-leaders",
            StartRole::Follower => "followers",
        }
    }
}

/// One drawn agent.
#[derive(Debug, Clone, Copy)]
pub struct Actor {
    pub id: u32,
    /// Swarm index (0 = the scenario's first).
    pub swarm: usize,
    pub role: StartRole,
    pub colour: RGBColor,
}

/// The drawn agents (ids ascending) and their legend.
#[derive(Debug, Clone)]
pub struct Cast {
    pub actors: Vec<Actor>,
    /// Drawn one colour each (at most `INDIVIDUAL_MAX` agents), not by group.
    pub individual: bool,
    /// Agents in the scenario, drawn or not.
    pub total: usize,
}

/// Every agent's swarm and start role, in id order (ids 1..=n).
fn roles(scenario: &Scenario) -> Vec<(usize, StartRole)> {
    let mut all = Vec::new();
    for (s, swarm) in scenario.swarms().iter().enumerate() {
        let followers = slots(swarm.formation, swarm.followers());
        let mut parent = vec![false; followers.len()];
        for slot in &followers {
            if slot.parent > 0 {
                parent[slot.parent - 1] = true;
            }
        }
        all.push((s, StartRole::Leader));
        all.extend(parent.iter().map(|&p| (s, if p { StartRole::SubLeader } else { StartRole::Follower })));
    }
    all
}

/// Picks at most `most` agents to draw: every swarm's leader, then the room left shared evenly
/// between sub-leaders and followers (what one role cannot use goes to the other), each role's
/// share spread evenly over its ids, first and last included; returned in id order.
fn pick(all: &[(usize, StartRole)], most: usize) -> Vec<u32> {
    if all.len() <= most {
        return (1..=all.len() as u32).collect();
    }
    let of_role = |role: StartRole| -> Vec<u32> { all.iter().zip(1u32..).filter(|((_, r), _)| *r == role).map(|(_, id)| id).collect() };
    let leaders = of_role(StartRole::Leader);
    let (subs, followers) = (of_role(StartRole::SubLeader), of_role(StartRole::Follower));
    let mut chosen: Vec<u32> = spread(&leaders, most);
    let room = most - chosen.len();
    let sub_room = (room / 2).max(room.saturating_sub(followers.len())).min(subs.len());
    chosen.extend(spread(&subs, sub_room));
    chosen.extend(spread(&followers, room - sub_room));
    chosen.sort_unstable();
    chosen
}

/// At most `room` of `ids`, evenly spread, first and last included.
fn spread(ids: &[u32], room: usize) -> Vec<u32> {
    match room {
        0 => Vec::new(),
        _ if ids.len() <= room => ids.to_vec(),
        1 => vec![ids[0]],
        _ => (0..room).map(|k| ids[k * (ids.len() - 1) / (room - 1)]).collect(),
    }
}

/// The cast of `scenario`'s pictures: at most `most` agents (`pick`), coloured one each or by
/// group.
pub fn cast(scenario: &Scenario, most: usize) -> Cast {
    let all = roles(scenario);
    let ids = pick(&all, most.max(1));
    let individual = ids.len() <= INDIVIDUAL_MAX;
    let actors = ids
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let (swarm, role) = all[id as usize - 1];
            let colour = if individual { TAB10[k] } else { SWARM_SHADES[swarm % SWARM_SHADES.len()][role as usize] };
            Actor { id, swarm, role, colour }
        })
        .collect();
    Cast { actors, individual, total: all.len() }
}

impl Cast {
    /// The actor drawn for agent `id`, if it is drawn.
    pub fn actor(&self, id: u32) -> Option<&Actor> {
        self.actors.binary_search_by_key(&id, |a| a.id).ok().map(|k| &self.actors[k])
    }

    /// Indices into `actors` in drawing order: by group, the role with the lowest `layer` first
    /// (then by id); one agent each, in id order.
    pub fn in_drawing_order(&self, layer: impl Fn(StartRole) -> u8) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.actors.len()).collect();
        if !self.individual {
            order.sort_by_key(|&k| (layer(self.actors[k].role), self.actors[k].id));
        }
        order
    }

    /// One legend line per agent, or per swarm and role with how many are drawn; lines
    /// `width_px(role)` wide, as drawn.
    pub fn legend(&self, width_px: impl Fn(StartRole) -> u32) -> Vec<LegendEntry> {
        if self.individual {
            return self
                .actors
                .iter()
                .map(|a| {
                    let role = if a.role == StartRole::Leader { " (leader)" } else { "" };
                    LegendEntry::new(format!("agent {}{role}", a.id), Swatch::Line(a.colour.into(), width_px(a.role)))
                })
                .collect();
        }
        let swarms = self.actors.iter().map(|a| a.swarm).max().map_or(1, |s| s + 1);
        let mut groups: Vec<(usize, StartRole, RGBColor, usize)> = Vec::new();
        for a in &self.actors {
            match groups.iter_mut().find(|g| g.0 == a.swarm && g.1 == a.role) {
                Some(g) => g.3 += 1,
                None => groups.push((a.swarm, a.role, a.colour, 1)),
            }
        }
        groups.sort_by_key(|g| (g.0, g.1));
        groups
            .into_iter()
            .map(|(swarm, role, colour, n)| {
                let whose = if swarms > 1 { format!("swarm {} ", swarm + 1) } else { String::new() };
                let count = if role == StartRole::Leader { String::new() } else { format!(" ({n})") };
                LegendEntry::new(format!("{whose}{}{count}", role.plural()), Swatch::Line(colour.into(), width_px(role)))
            })
            .collect()
    }

    /// ", 120 of 5001 agents drawn" for captions, or nothing when all are drawn.
    pub fn drawn_note(&self) -> String {
        if self.actors.len() == self.total { String::new() } else { format!(", {} of {} agents drawn", self.actors.len(), self.total) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roles_of(leaders: usize, subs: usize, followers: usize) -> Vec<(usize, StartRole)> {
        let mut all = vec![(0, StartRole::Leader); leaders];
        all.extend(vec![(0, StartRole::SubLeader); subs]);
        all.extend(vec![(0, StartRole::Follower); followers]);
        all
    }

    #[test]
    fn a_small_swarm_is_drawn_whole() {
        assert_eq!(pick(&roles_of(1, 0, 3), 40), vec![1, 2, 3, 4]);
    }

    #[test]
    fn a_big_swarm_keeps_its_leaders_and_spreads_the_rest() {
        // Agent 1 leads, 2..=5 are sub-leaders, 6..=105 followers; room for 10: the leader,
        // the four sub-leaders (half the room would be 4.5) and five followers spread out.
        let chosen = pick(&roles_of(1, 4, 100), 10);
        assert_eq!(chosen, vec![1, 2, 3, 4, 5, 6, 30, 55, 80, 105]);
        // Many of both: the room is shared evenly.
        let chosen = pick(&roles_of(1, 300, 900), 21);
        assert_eq!(chosen.iter().filter(|&&id| (2..=301).contains(&id)).count(), 10);
        assert_eq!(chosen.iter().filter(|&&id| id > 301).count(), 10);
        assert_eq!(chosen[..2], [1, 2]);
        assert_eq!(*chosen.last().unwrap(), 1201);
    }
}
