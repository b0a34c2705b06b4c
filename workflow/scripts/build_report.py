import logging

from kimono_pipeline.report import run

logging.basicConfig(filename=snakemake.log[0], level=logging.INFO)
inp = snakemake.input
stages = ("clean", "register", "correspond", "measure")
size = run(
    summary_tsv=inp.summary,
    stage_jsons={sid: {s: inp[s][i] for s in stages} for i, sid in enumerate(snakemake.params.scans)},
    dimensions_csv=inp.dimensions,
    library_json=inp.library,
    bodies={
        b: {"fit": inp.fits[i], "metrics": inp.metrics[i], "renders": inp.renders[i]}
        for i, b in enumerate(snakemake.params.bodies)
    },
    figure_jsons=list(inp.figures),
    out_html=snakemake.output[0],
)
logging.info("wrote %s (%d bytes)", snakemake.output[0], size)
