//! Keyboard and mouse as ECS data, so a game never touches winit.
//!
//! The window fills the [`Input`] resource (what is held now, what changed
//! since the last update, mouse motion summed over the update) and writes
//! one [`KeyInput`] or [`MouseMotion`] message per event, for systems that
//! prefer a stream. Keys are *physical* (layout-independent: `W` is the key
//! where QWERTY has W), which is what movement keys want.

use bevy_ecs::prelude::*;
use glam::Vec2;
use std::collections::HashSet;
use winit::keyboard::KeyCode;

/// A physical key. Keys Lantern does not name arrive as [`Key::Other`].
#[allow(missing_docs)]
#[rustfmt::skip]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    A, B, C, D, E, F, G, H, I, J, K, L, M, N, O, P, Q, R, S, T, U, V, W, X, Y, Z,
    Digit0, Digit1, Digit2, Digit3, Digit4, Digit5, Digit6, Digit7, Digit8, Digit9,
    Up, Down, Left, Right,
    Escape, Space, Enter, Tab, Backspace,
    ShiftLeft, ShiftRight, ControlLeft, ControlRight, AltLeft, AltRight,
    F1, F2, F3, F4, F5, F6, F7, F8, F9, F10, F11, F12,
    /// Any other key.
    Other,
}

/// A mouse button.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MouseButton {
    /// Left (primary).
    Left,
    /// Right (secondary).
    Right,
    /// Middle (wheel).
    Middle,
    /// Any other button.
    Other,
}

/// One key going down or up.
#[derive(Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct KeyInput {
    /// The key.
    pub key: Key,
    /// `true` when pressed, `false` when released. Auto-repeat is not reported.
    pub pressed: bool,
}

/// Raw mouse motion (not bound by the window edge), in device units (about pixels).
#[derive(Message, Clone, Copy, Debug, PartialEq)]
pub struct MouseMotion {
    /// Motion, x right and y down.
    pub delta: Vec2,
}

/// Keyboard and mouse state as of this update.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct Input {
    /// Keys held down.
    pub pressed: HashSet<Key>,
    /// Keys that went down since the last update.
    pub just_pressed: HashSet<Key>,
    /// Keys that went up since the last update.
    pub just_released: HashSet<Key>,
    /// Mouse buttons held down.
    pub buttons: HashSet<MouseButton>,
    /// Raw mouse motion summed since the last update.
    pub mouse_delta: Vec2,
    /// Cursor position in window pixels from the top-left, while it is over the window.
    pub cursor: Option<Vec2>,
}

impl Input {
    /// Whether `key` is held.
    pub fn is_pressed(&self, key: Key) -> bool {
        self.pressed.contains(&key)
    }

    /// Whether `key` went down since the last update.
    pub fn just_pressed(&self, key: Key) -> bool {
        self.just_pressed.contains(&key)
    }

    /// Records a key change. Returns whether it was a change (not a repeat).
    pub fn key(&mut self, key: Key, pressed: bool) -> bool {
        if pressed {
            let new = self.pressed.insert(key);
            if new {
                self.just_pressed.insert(key);
            }
            new
        } else {
            let was = self.pressed.remove(&key);
            if was {
                self.just_released.insert(key);
            }
            was
        }
    }

    /// Clears what is per-update (`just_*`, `mouse_delta`); held keys stay.
    pub fn end_update(&mut self) {
        self.just_pressed.clear();
        self.just_released.clear();
        self.mouse_delta = Vec2::ZERO;
    }

    /// Releases everything held (the window lost focus: no key-up will come).
    pub fn release_all(&mut self) {
        self.just_released.extend(self.pressed.drain());
        self.buttons.clear();
    }
}

/// The [`Key`] for a winit physical key code.
#[rustfmt::skip]
pub fn key_from_winit(code: KeyCode) -> Key {
    use KeyCode as C;
    const LETTERS: [Key; 26] = [
        Key::A, Key::B, Key::C, Key::D, Key::E, Key::F, Key::G, Key::H, Key::I, Key::J, Key::K, Key::L, Key::M,
        Key::N, Key::O, Key::P, Key::Q, Key::R, Key::S, Key::T, Key::U, Key::V, Key::W, Key::X, Key::Y, Key::Z,
    ];
    const LETTER_CODES: [KeyCode; 26] = [
        C::KeyA, C::KeyB, C::KeyC, C::KeyD, C::KeyE, C::KeyF, C::KeyG, C::KeyH, C::KeyI, C::KeyJ, C::KeyK, C::KeyL,
        C::KeyM, C::KeyN, C::KeyO, C::KeyP, C::KeyQ, C::KeyR, C::KeyS, C::KeyT, C::KeyU, C::KeyV, C::KeyW, C::KeyX,
        C::KeyY, C::KeyZ,
    ];
    const DIGITS: [Key; 10] = [
        Key::Digit0, Key::Digit1, Key::Digit2, Key::Digit3, Key::Digit4, Key::Digit5, Key::Digit6, Key::Digit7,
        Key::Digit8, Key::Digit9,
    ];
    const DIGIT_CODES: [KeyCode; 10] = [
        C::Digit0, C::Digit1, C::Digit2, C::Digit3, C::Digit4, C::Digit5, C::Digit6, C::Digit7, C::Digit8, C::Digit9,
    ];
    const F_KEYS: [Key; 12] = [
        Key::F1, Key::F2, Key::F3, Key::F4, Key::F5, Key::F6, Key::F7, Key::F8, Key::F9, Key::F10, Key::F11, Key::F12,
    ];
    const F_CODES: [KeyCode; 12] = [
        C::F1, C::F2, C::F3, C::F4, C::F5, C::F6, C::F7, C::F8, C::F9, C::F10, C::F11, C::F12,
    ];
    let table = LETTER_CODES
        .iter()
        .zip(LETTERS)
        .chain(DIGIT_CODES.iter().zip(DIGITS))
        .chain(F_CODES.iter().zip(F_KEYS));
    for (&c, k) in table {
        if c == code {
            return k;
        }
    }
    match code {
        C::ArrowUp => Key::Up,
        C::ArrowDown => Key::Down,
        C::ArrowLeft => Key::Left,
        C::ArrowRight => Key::Right,
        C::Escape => Key::Escape,
        C::Space => Key::Space,
        C::Enter | C::NumpadEnter => Key::Enter,
        C::Tab => Key::Tab,
        C::Backspace => Key::Backspace,
        C::ShiftLeft => Key::ShiftLeft,
        C::ShiftRight => Key::ShiftRight,
        C::ControlLeft => Key::ControlLeft,
        C::ControlRight => Key::ControlRight,
        C::AltLeft => Key::AltLeft,
        C::AltRight => Key::AltRight,
        _ => Key::Other,
    }
}

/// The [`MouseButton`] for a winit button.
pub fn button_from_winit(button: winit::event::MouseButton) -> MouseButton {
    match button {
        winit::event::MouseButton::Left => MouseButton::Left,
        winit::event::MouseButton::Right => MouseButton::Right,
        winit::event::MouseButton::Middle => MouseButton::Middle,
        _ => MouseButton::Other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn movement_keys_map_to_their_names() {
        assert_eq!(key_from_winit(KeyCode::KeyW), Key::W);
        assert_eq!(key_from_winit(KeyCode::KeyA), Key::A);
        assert_eq!(key_from_winit(KeyCode::KeyS), Key::S);
        assert_eq!(key_from_winit(KeyCode::KeyD), Key::D);
        assert_eq!(key_from_winit(KeyCode::KeyR), Key::R);
        assert_eq!(key_from_winit(KeyCode::Digit7), Key::Digit7);
        assert_eq!(key_from_winit(KeyCode::F11), Key::F11);
        assert_eq!(key_from_winit(KeyCode::ArrowLeft), Key::Left);
        assert_eq!(key_from_winit(KeyCode::Escape), Key::Escape);
        assert_eq!(key_from_winit(KeyCode::NumpadEnter), Key::Enter);
        assert_eq!(key_from_winit(KeyCode::CapsLock), Key::Other);
    }

    #[test]
    fn input_tracks_changes_per_update() {
        let mut input = Input::default();
        assert!(input.key(Key::W, true));
        assert!(!input.key(Key::W, true), "a repeat is not a change");
        assert!(input.is_pressed(Key::W) && input.just_pressed(Key::W));
        input.end_update();
        assert!(input.is_pressed(Key::W) && !input.just_pressed(Key::W));
        assert!(input.key(Key::W, false));
        assert!(input.just_released.contains(&Key::W) && !input.is_pressed(Key::W));
        input.key(Key::A, true);
        input.release_all();
        assert!(input.pressed.is_empty() && input.just_released.contains(&Key::A));
    }
}
