import logging

from kimono_pipeline.scan.summary import run_table

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
logging.info("%d scans", run_table(snakemake.input.summaries, snakemake.input.manifest, snakemake.output[0]))
