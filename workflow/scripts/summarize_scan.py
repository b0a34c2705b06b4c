import logging

from kimono_pipeline.scan.summary import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
logging.info("%s", run(snakemake.params.scan_dir, snakemake.output[0]))
