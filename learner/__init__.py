"""The domain-independent case-based reasoner: XML feature spec (validated by XSD), feature
extraction by XPath over XML packets, distance metrics, the SQLite case library, retrieval strategies,
retrieval-weight learning, reuse, revise and retain. It knows nothing of slingshots or robots and
imports nothing of web_tablet, robot or app."""
