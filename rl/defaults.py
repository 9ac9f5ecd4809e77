"""The defaults of ``rl``'s library and commands that more than one module uses, each in one
place (and importable without loading torch, for a command's ``--help``)."""

#: Seeds go to numpy's legacy global generator (via SB3), which takes 0 .. 2^32 - 1.
MAX_SEED = 2**32 - 1
#: Test-set episodes a policy is evaluated on by default: the whole set, at most this many.
EVAL_EPISODES = 500
#: Episodes per noise in the noise-robustness test by default (Table 5's 100), at most the set's size.
NOISE_EPISODES = 100
#: Episodes between a training run's checkpoints by default.
CHECKPOINT_EVERY = 50
