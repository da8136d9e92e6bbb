//! Colour maps off the UI thread. A view's colours (the ranking, the patches, the geodesic
//! distortion: tens of milliseconds for a body) are computed on a thread of their own from a
//! snapshot of the scene; meanwhile the view shows its new mesh in the colours it had, and it
//! takes the new ones when they come. A newer ask for a view supersedes an older one.

use std::collections::HashMap;
use std::sync::mpsc::{Sender, TryRecvError};
use std::thread::JoinHandle;

use super::*;

/// One view's colours to compute.
struct Ask {
    role: Role,
    ticket: u64,
    map: ColourMap,
    scene: Scene,
}

/// The colouring thread and each view's newest ticket.
pub(super) struct Colourer {
    asks: Option<Sender<Ask>>,
    answers: Receiver<(Role, u64, Colouring)>,
    thread: Option<JoinHandle<()>>,
    /// Each view's newest ticket: an answer to an older one is dropped.
    tickets: PerRole<u64>,
    /// Whether the newest ask of each view is still unanswered.
    pending: PerRole<bool>,
}

impl Colourer {
    /// Starts the thread; `notify` is called after every answer (the window asks for a
    /// repaint).
    pub(super) fn spawn(notify: impl Fn() + Send + 'static) -> Colourer {
        let (asks, inbox) = channel::<Ask>();
        let (outbox, answers) = channel();
        let thread = std::thread::Builder::new()
            .name("iep colour maps".into())
            .spawn(move || {
                while let Ok(first) = inbox.recv() {
                    // Only each view's newest ask is worth computing.
                    let mut newest = HashMap::from([(first.role, first)]);
                    loop {
                        match inbox.try_recv() {
                            Ok(ask) => {
                                newest.insert(ask.role, ask);
                            }
                            Err(TryRecvError::Empty) => break,
                            Err(TryRecvError::Disconnected) => return,
                        }
                    }
                    for ask in newest.into_values() {
                        let colouring = ask.scene.colouring(ask.map, ask.role);
                        let _ = outbox.send((ask.role, ask.ticket, colouring));
                        notify();
                    }
                }
            })
            .expect("spawning the colour-map thread");
        Colourer {
            asks: Some(asks),
            answers,
            thread: Some(thread),
            tickets: PerRole::default(),
            pending: PerRole::default(),
        }
    }

    /// Asks for `role`'s colours of `map` on `scene`, superseding any earlier ask for it.
    pub(super) fn ask(&mut self, role: Role, map: ColourMap, scene: &Scene) {
        self.tickets[role] += 1;
        self.pending[role] = true;
        if let Some(asks) = &self.asks {
            let _ = asks.send(Ask {
                role,
                ticket: self.tickets[role],
                map,
                scene: scene.clone(),
            });
        }
    }

    /// Whether any view's colours are still being computed.
    pub(super) fn busy(&self) -> bool {
        self.pending.iter().any(|(_, &p)| p)
    }

    /// The answers that came to each view's newest ask.
    pub(super) fn answers(&mut self) -> Vec<(Role, Colouring)> {
        let mut out = Vec::new();
        while let Ok((role, ticket, colouring)) = self.answers.try_recv() {
            if ticket == self.tickets[role] {
                self.pending[role] = false;
                out.push((role, colouring));
            }
        }
        out
    }
}

impl Drop for Colourer {
    fn drop(&mut self) {
        self.asks = None; // closes the channel: the thread ends after its current map
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::*;

    #[test]
    fn a_newer_ask_supersedes_an_older_one_and_answers_come_from_another_thread() {
        let sphere = Arc::new(iep_geom::primitives::icosphere(3));
        let loaded = Loaded {
            mesh: sphere.clone(),
            path: "sphere".into(),
        };
        let scene = Scene {
            pose: loaded.clone(),
            shape: loaded,
            result: None,
        };
        let (tx, rx) = channel();
        let ui_thread = std::thread::current().id();
        let mut colourer = Colourer::spawn(move || {
            let _ = tx.send(std::thread::current().id());
        });
        colourer.ask(Role::Pose, ColourMap::Patches, &scene);
        colourer.ask(Role::Pose, ColourMap::Ranking, &scene);
        assert!(colourer.busy());
        let start = Instant::now();
        let mut answers = Vec::new();
        while colourer.busy() {
            assert!(start.elapsed() < Duration::from_secs(60), "no answer");
            std::thread::sleep(Duration::from_millis(5));
            answers.extend(colourer.answers());
        }
        assert_ne!(rx.recv().unwrap(), ui_thread, "computed on the UI thread");
        // Only the newest ask's colours are taken: the ranking's.
        let [(role, colouring)] = answers.as_slice() else {
            panic!("{} answers", answers.len());
        };
        assert_eq!(*role, Role::Pose);
        assert_eq!(colouring, &scene.colouring(ColourMap::Ranking, Role::Pose));
    }
}
