"""The sequencer: the controller's tick as a program on one datapath, for small parts
(docs/sequencer.md). `SequencerController` has the lane controller's ports."""

from .controller import SequencerController

__all__ = ["SequencerController"]
