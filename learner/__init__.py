"""The domain-independent case-based reasoner: XML feature spec (validated by XSD), feature
extraction by XPath over XML packets, distance metrics, the SQLite case library, retrieval strategies,
retrieval-weight learning, reuse, revise and retain. It knows nothing of slingshots or robots and
imports nothing of web_tablet, robot or app.

The API others call: `learner.core.Learner` (the CBR cycle), `learner.library.CaseLibrary`,
`learner.spec.load_spec / parse_spec / check_spec / SpecError`, `learner.metrics.register_metric`,
`learner.retrieval.AdaptiveRetriever / KNNRetriever / RandomRetriever`, `learner.outcome.Outcome`."""
