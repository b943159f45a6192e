from swarmjax.cli import run

run()
