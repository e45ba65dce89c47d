//! The keys of `hil top` and the view's modes: pure state, no terminal.
//!
//! | key | does |
//! |---|---|
//! | `q`, Ctrl+C | quit |
//! | `p` | pause / resume the display (samples are still taken, nothing is lost) |
//! | `tab` | next stack |
//! | `s` | type a new setpoint; Enter sends it, Esc cancels |
//! | `?` | help (Esc closes it) |

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::live::SetpointSink;
use super::state::Snapshot;

/// What the caller must do after a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Nothing beyond redrawing.
    None,
    /// Leave `hil top`.
    Quit,
    /// Switch to the next stack.
    NextStack,
}

/// The modes and messages of the view.
#[derive(Debug, Clone, Default)]
pub struct App {
    /// The display is frozen on [`App::frozen`].
    pub paused: bool,
    /// The help is shown.
    pub help: bool,
    /// A setpoint being typed.
    pub input: Option<String>,
    /// The last message (setpoint sent, bad value, ...).
    pub message: Option<String>,
    /// The snapshot shown while paused.
    pub frozen: Option<Snapshot>,
}

impl App {
    /// Handle one key press; a setpoint typed and confirmed goes to `sink`.
    pub fn on_key(&mut self, key: KeyEvent, sink: &mut dyn SetpointSink) -> Action {
        if key.code == KeyCode::Char('c') && key.modifiers.contains(KeyModifiers::CONTROL) {
            return Action::Quit;
        }
        if let Some(text) = &mut self.input {
            match key.code {
                KeyCode::Enter => {
                    let text = self.input.take().unwrap_or_default();
                    self.message = Some(match text.trim().parse::<f64>() {
                        Ok(v) if v.is_finite() => match sink.send(v) {
                            Ok(()) => format!("setpoint y_r = {v} sent"),
                            Err(e) => format!("setpoint {v} not sent: {e:#}"),
                        },
                        _ => format!("setpoint `{}`: not a finite number", text.trim()),
                    });
                }
                KeyCode::Esc => {
                    self.input = None;
                    self.message = Some("setpoint cancelled".into());
                }
                KeyCode::Backspace => {
                    text.pop();
                }
                KeyCode::Char(c)
                    if (c.is_ascii_digit() || "+-.eE".contains(c)) && text.len() < 24 =>
                {
                    text.push(c);
                }
                _ => {}
            }
            return Action::None;
        }
        match key.code {
            KeyCode::Char('q') => Action::Quit,
            KeyCode::Esc => {
                self.help = false;
                Action::None
            }
            KeyCode::Char('p') => {
                self.paused = !self.paused;
                if !self.paused {
                    self.frozen = None;
                }
                Action::None
            }
            KeyCode::Char('?') => {
                self.help = !self.help;
                Action::None
            }
            KeyCode::Tab => Action::NextStack,
            KeyCode::Char('s') => {
                self.input = Some(String::new());
                self.message = None;
                Action::None
            }
            _ => Action::None,
        }
    }

    /// The snapshot to draw: the frozen one while paused (frozen at the first call after
    /// `p`), else `live`.
    pub fn shown<'a>(&'a mut self, live: &'a Snapshot) -> &'a Snapshot {
        if self.paused {
            self.frozen.get_or_insert_with(|| live.clone())
        } else {
            live
        }
    }
}
