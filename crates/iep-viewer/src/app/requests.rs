//! Transfer requests and their replies: what is asked of the worker, which answer is shown,
//! and the latency bookkeeping.

use super::*;

/// The bookkeeping of transfer requests: which pair they are for, which was sent last and
/// which is on screen, and when each unanswered one was sent.
#[derive(Debug, Default)]
pub(super) struct Requests {
    /// Bumped for every new pair; replies for an older pair are dropped.
    pub(super) generation: u64,
    /// Bumped whenever the controls or the method change: a reply of an older epoch is shown
    /// (the newest is on its way) but never cached for the motion.
    pub(super) epoch: u64,
    /// The id of the last request sent.
    pub(super) next_id: u64,
    /// The id of the result on screen.
    pub(super) shown_id: u64,
    /// Unanswered requests and when they were sent.
    pub(super) sent: Vec<(u64, Instant)>,
}

/// How long the last result took: to draw, to transfer on the worker, and from its request to
/// the screen.
#[derive(Debug, Default)]
pub(super) struct Timings {
    /// Drawing the three views, GPU work waited for.
    pub(super) draw: Option<Duration>,
    /// The transfer on the worker.
    pub(super) transfer: Option<Duration>,
    /// From the request to the frame that shows its result.
    pub(super) latency: Option<Duration>,
}

impl Requests {
    /// The key of a request for `frame` made now.
    pub(super) fn key(&self, frame: usize) -> Key {
        Key {
            generation: self.generation,
            epoch: self.epoch,
            frame,
        }
    }

    /// Whether a reply for `key` may be kept for its frame of the motion: it was computed
    /// for this pair with the controls and method now in use.
    pub(super) fn cacheable(&self, key: Key) -> bool {
        key.generation == self.generation && key.epoch == self.epoch
    }
}

impl ViewerApp {
    /// Asks for the result of the current method and controls.
    pub(super) fn request_result(&mut self) {
        let request = match self.transfer.route {
            Route::Geometric => Request::Geometric {
                blend: self.transfer.controls.blend,
            },
            Route::Model if self.maps_frames() => Request::Mapped,
            Route::Model => {
                let (Some(codes), ModelState::Ready { metadata, .. }) =
                    (&self.transfer.codes, &self.transfer.model)
                else {
                    self.ask_codes();
                    return;
                };
                Request::model(
                    codes,
                    &self.transfer.controls,
                    &metadata.pose_pca,
                    self.transfer.refine,
                )
            }
        };
        self.transfer.requests.next_id += 1;
        self.transfer
            .requests
            .sent
            .push((self.transfer.requests.next_id, Instant::now()));
        self.worker.send(Job::Result {
            key: self.transfer.requests.key(self.frame()),
            id: self.transfer.requests.next_id,
            request,
        });
    }

    /// Asks the worker for the codes of the frame on screen, once, where a's motion was
    /// played through its correspondence (its frames were not encoded) and the controls now
    /// need them; the result is asked for when they come.
    fn ask_codes(&mut self) {
        if self.motion.is_none() || self.transfer.codes_asked {
            return;
        }
        self.transfer.codes_asked = true;
        self.worker.send(Job::Frame {
            generation: self.transfer.requests.generation,
            frame: self.frame(),
            pose: self.scene.pose.mesh.clone(),
            encode: true,
        });
    }

    pub(super) fn handle_replies(&mut self) {
        while let Some(reply) = self.worker.try_recv() {
            match reply {
                Reply::Model(Ok((metadata, path))) => {
                    self.transfer.controls = Controls::reset(metadata.pose_pca.std.len());
                    self.status.message = Some(format!("model {}", path.display()));
                    self.transfer.model = ModelState::Ready {
                        metadata: Box::new(metadata),
                        path,
                    };
                }
                Reply::Model(Err(e)) => {
                    if let ModelState::Loading(path) = &self.transfer.model {
                        self.transfer.model =
                            ModelState::Missing(format!("{}: unusable", path.display()));
                    }
                    self.status.error = Some(e.into());
                }
                Reply::Codes {
                    generation,
                    frame,
                    codes,
                } if generation == self.transfer.requests.generation && frame == self.frame() => {
                    match codes {
                        Ok(codes) => {
                            self.transfer.codes = Some(codes);
                            let cached = self
                                .motion
                                .as_ref()
                                .is_some_and(|m| m.cache.contains_key(&m.frame));
                            if self.transfer.route == Route::Model && !cached {
                                self.request_result();
                            }
                        }
                        Err(e) => self.status.error = Some(e.into()),
                    }
                }
                Reply::Result {
                    key,
                    id,
                    result,
                    elapsed,
                } if key.generation == self.transfer.requests.generation
                    && id > self.transfer.requests.shown_id =>
                {
                    // This reply answers its request and every older one (the worker skips
                    // to the newest), whether it brings a mesh or an error.
                    self.transfer.requests.shown_id = id;
                    let answered = self
                        .transfer
                        .requests
                        .sent
                        .iter()
                        .position(|(i, _)| *i == id);
                    let sent = answered
                        .and_then(|pos| self.transfer.requests.sent.drain(..=pos).next_back());
                    match result {
                        Ok(mesh) => {
                            self.transfer.timings.transfer = Some(elapsed);
                            if let Some((_, at)) = sent {
                                self.transfer.timings.latency = Some(at.elapsed());
                            }
                            if let Some(motion) = &mut self.motion
                                && self.transfer.requests.cacheable(key)
                            {
                                motion.cache.insert(key.frame, mesh.clone());
                            }
                            if key.frame == self.frame() {
                                self.set_result(mesh);
                            }
                        }
                        Err(e) => self.status.error = Some(e.into()),
                    }
                }
                _ => {} // a reply for a pair that is gone
            }
        }
    }

    pub(super) fn set_result(&mut self, mesh: Arc<Mesh>) {
        self.scene.result = Some(mesh);
        // Maps of b and the result depend on the result.
        self.view.outdate(Role::Shape);
        self.view.outdate(Role::Result);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_result_asked_before_the_controls_changed_is_not_cached() {
        let mut requests = Requests::default();
        let before = requests.key(3);
        assert!(requests.cacheable(before));
        // What forget_frames does when the controls, the method or b change.
        requests.epoch += 1;
        assert!(!requests.cacheable(before), "a stale frame would replay");
        assert!(requests.cacheable(requests.key(3)));
        let old_pair = requests.key(3);
        requests.generation += 1;
        assert!(!requests.cacheable(old_pair));
    }
}
