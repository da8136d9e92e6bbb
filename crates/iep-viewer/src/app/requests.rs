//! Transfer requests and their replies: what is asked of the worker, which answer is shown,
//! and the latency bookkeeping.

use super::*;

impl ViewerApp {
    /// Asks for the result of the current method and controls.
    pub(super) fn request_result(&mut self) {
        let request = match self.method {
            Method::Geometric => Request::Geometric {
                blend: self.controls.blend,
            },
            Method::Model => {
                let (Some(codes), ModelState::Ready { metadata, .. }) = (&self.codes, &self.model)
                else {
                    return;
                };
                Request::Model {
                    code: self
                        .controls
                        .code(&codes.pose, &codes.shape, &metadata.pose_pca),
                    refine: self.refine,
                }
            }
        };
        self.next_id += 1;
        self.sent.push((self.next_id, Instant::now()));
        self.worker.send(Job::Result {
            generation: self.generation,
            id: self.next_id,
            request,
        });
    }

    pub(super) fn handle_replies(&mut self) {
        while let Some(reply) = self.worker.try_recv() {
            match reply {
                Reply::Model(Ok((metadata, path))) => {
                    self.controls = Controls::reset(metadata.pose_pca.std.len());
                    self.message = Some(format!("model {}", path.display()));
                    self.model = ModelState::Ready {
                        metadata: Box::new(metadata),
                        path,
                    };
                }
                Reply::Model(Err(e)) => {
                    if let ModelState::Loading(path) = &self.model {
                        self.model = ModelState::Missing(format!("{}: unusable", path.display()));
                    }
                    self.error = Some(e);
                }
                Reply::Codes { generation, codes } if generation == self.generation => {
                    match codes {
                        Ok(codes) => {
                            self.codes = Some(codes);
                            if self.method == Method::Model {
                                self.request_result();
                            }
                        }
                        Err(e) => self.error = Some(e),
                    }
                }
                Reply::Result {
                    generation,
                    id,
                    result,
                    elapsed,
                } if generation == self.generation && id > self.shown_id => match result {
                    Ok(mesh) => {
                        self.shown_id = id;
                        self.transfer_time = Some(elapsed);
                        if let Some(pos) = self.sent.iter().position(|(i, _)| *i == id) {
                            self.latency = Some(self.sent[pos].1.elapsed());
                            self.sent.drain(..=pos);
                        }
                        self.set_result(mesh);
                    }
                    Err(e) => self.error = Some(e),
                },
                _ => {} // a reply for a pair that is gone
            }
        }
    }

    pub(super) fn set_result(&mut self, mesh: Arc<Mesh>) {
        self.scene.result = Some(mesh);
        // Maps of b and the result depend on the result.
        self.colourings[Role::Shape] = None;
        self.colourings[Role::Result] = None;
    }
}
