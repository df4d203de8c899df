//! The viewer's controls: keys and mouse motion to [`Action`]s, and the list `--help` and the
//! H key print.

use winit::event::{ElementState, MouseButton, MouseScrollDelta};
use winit::keyboard::{Key, NamedKey};

pub const HELP: &str = "\
Controls:
  left drag            orbit the camera around its target
  right or middle drag pan the camera
  wheel                zoom
  shift + left drag    turn the light (across: about z; up and down: about x)
  arrow keys           turn the light by 5 degrees
  M                    next render mode (fragment, texture, floor)
  [ and ]              one band fewer or more (more than the bake's bakes again)
  G                    next surface (patch, plane, torus, the scene's mesh file)
  L                    next level of detail (the scene's rule, then 0 to 3: S to S/8 shells)
  R                    reload the scene file (bakes again only if its bake inputs changed)
  C                    back to the scene's camera
  D                    fur dynamics on or off (gravity, the mesh's motion, wind)
  Space                pause or play the animation (--animation, or the scene's mesh.animation)
  P                    screenshot (--screenshot FILE, else furprt-view-N.png)
  H                    this list
  Q or Escape          quit";

/// What an input asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Radians about z and up.
    Orbit(f32, f32),
    /// View heights right and up.
    Pan(f32, f32),
    /// Distance factor.
    Zoom(f32),
    /// Degrees of azimuth and elevation.
    TurnLight(f64, f64),
    NextMode,
    /// One band more (+1) or fewer (−1).
    Bands(i32),
    NextMesh,
    NextLod,
    Reload,
    ResetCamera,
    /// Pause or play the animation.
    Pause,
    /// Fur dynamics on or off.
    Dynamics,
    Screenshot,
    Help,
    Quit,
}

/// A key by name, for scripted presses (`--keys`): `left`, `right`, `up`, `down`, `escape`,
/// `f1`, `space`, or the character itself.
pub fn key_named(name: &str) -> Key {
    match name.to_lowercase().as_str() {
        "left" => Key::Named(NamedKey::ArrowLeft),
        "right" => Key::Named(NamedKey::ArrowRight),
        "up" => Key::Named(NamedKey::ArrowUp),
        "down" => Key::Named(NamedKey::ArrowDown),
        "escape" => Key::Named(NamedKey::Escape),
        "f1" => Key::Named(NamedKey::F1),
        "space" => Key::Named(NamedKey::Space),
        _ => Key::Character(name.into()),
    }
}

/// The action of a pressed key.
pub fn key_action(key: &Key) -> Option<Action> {
    Some(match key {
        Key::Named(NamedKey::ArrowLeft) => Action::TurnLight(-5.0, 0.0),
        Key::Named(NamedKey::ArrowRight) => Action::TurnLight(5.0, 0.0),
        Key::Named(NamedKey::ArrowUp) => Action::TurnLight(0.0, -5.0),
        Key::Named(NamedKey::ArrowDown) => Action::TurnLight(0.0, 5.0),
        Key::Named(NamedKey::Escape) => Action::Quit,
        Key::Named(NamedKey::F1) => Action::Help,
        Key::Named(NamedKey::Space) => Action::Pause,
        Key::Character(c) => match c.to_lowercase().as_str() {
            "m" => Action::NextMode,
            "[" => Action::Bands(-1),
            "]" => Action::Bands(1),
            "g" => Action::NextMesh,
            "l" => Action::NextLod,
            "r" => Action::Reload,
            "c" => Action::ResetCamera,
            "d" => Action::Dynamics,
            "p" => Action::Screenshot,
            "h" => Action::Help,
            "q" => Action::Quit,
            _ => return None,
        },
        _ => return None,
    })
}

/// Mouse buttons held, the shift key and the last cursor position.
#[derive(Default)]
pub struct Mouse {
    left: bool,
    pan: bool,
    pub shift: bool,
    last: Option<(f64, f64)>,
}

/// Radians of orbit per pixel of drag.
const ORBIT_PER_PIXEL: f32 = 0.01;
/// Degrees of light turn per pixel of drag.
const LIGHT_PER_PIXEL: f64 = 0.5;

impl Mouse {
    pub fn button(&mut self, button: MouseButton, state: ElementState) {
        let down = state == ElementState::Pressed;
        match button {
            MouseButton::Left => self.left = down,
            MouseButton::Right | MouseButton::Middle => self.pan = down,
            _ => {}
        }
    }

    /// The action of the cursor moving to `(x, y)` in a window `height` pixels high.
    pub fn moved(&mut self, x: f64, y: f64, height: u32) -> Option<Action> {
        let (lx, ly) = self.last.replace((x, y))?;
        let (dx, dy) = (x - lx, y - ly);
        if self.left && self.shift {
            Some(Action::TurnLight(
                dx * LIGHT_PER_PIXEL,
                dy * LIGHT_PER_PIXEL,
            ))
        } else if self.left {
            Some(Action::Orbit(
                -dx as f32 * ORBIT_PER_PIXEL,
                dy as f32 * ORBIT_PER_PIXEL,
            ))
        } else if self.pan {
            let h = height.max(1) as f32;
            Some(Action::Pan(-dx as f32 / h, dy as f32 / h))
        } else {
            None
        }
    }
}

/// The zoom of a wheel turn: 10 % closer per line up.
pub fn wheel(delta: MouseScrollDelta) -> Action {
    let lines = match delta {
        MouseScrollDelta::LineDelta(_, y) => y,
        MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
    };
    Action::Zoom(0.9f32.powf(lines))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_key_has_its_action() {
        for (k, a) in [
            ("m", Action::NextMode),
            ("]", Action::Bands(1)),
            ("[", Action::Bands(-1)),
            ("g", Action::NextMesh),
            ("l", Action::NextLod),
            ("R", Action::Reload),
            ("p", Action::Screenshot),
            ("d", Action::Dynamics),
            ("q", Action::Quit),
        ] {
            assert_eq!(key_action(&Key::Character(k.into())), Some(a), "{k}");
            // The help's first column names the key.
            let listed = HELP.lines().any(|l| {
                l.get(..21)
                    .is_some_and(|key| key.split_whitespace().any(|w| w.eq_ignore_ascii_case(k)))
            });
            assert!(listed, "{k} is not in the help");
        }
        assert_eq!(key_action(&Key::Character("x".into())), None);
        assert_eq!(key_action(&key_named("space")), Some(Action::Pause));
        assert!(HELP.lines().any(|l| l.starts_with("  Space ")));
    }

    #[test]
    fn a_drag_orbits_pans_or_turns_the_light_by_the_buttons_held() {
        let mut m = Mouse::default();
        assert_eq!(m.moved(10.0, 10.0, 100), None);
        assert_eq!(m.moved(20.0, 10.0, 100), None, "no button held");
        m.button(MouseButton::Left, ElementState::Pressed);
        let Some(Action::Orbit(a, e)) = m.moved(30.0, 15.0, 100) else {
            panic!("a left drag orbits");
        };
        assert!((a + 0.1).abs() < 1e-6 && (e - 0.05).abs() < 1e-6, "{a} {e}");
        m.shift = true;
        assert_eq!(m.moved(32.0, 15.0, 100), Some(Action::TurnLight(1.0, 0.0)));
        m.shift = false;
        m.button(MouseButton::Left, ElementState::Released);
        m.button(MouseButton::Right, ElementState::Pressed);
        assert_eq!(m.moved(42.0, 25.0, 100), Some(Action::Pan(-0.1, 0.1)));
        assert_eq!(
            wheel(MouseScrollDelta::LineDelta(0.0, 1.0)),
            Action::Zoom(0.9)
        );
    }
}
