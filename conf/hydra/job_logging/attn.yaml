# Hydra's default job logging, but the job's log file (<job>.log in its folder) is made at its
# first record (`delay`), not at the job's start: a refused command, which logs nothing,
# leaves an existing folder exactly as it was (tests/test_hardening.py).
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
  file:
    class: logging.FileHandler
    formatter: simple
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    delay: true
root:
  level: INFO
  handlers: [console, file]
disable_existing_loggers: false
