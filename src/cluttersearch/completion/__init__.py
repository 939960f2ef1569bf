"""Shape completion with known free space (paper section 4.2).

Built so far: the object grid geometry and the dataset synthesis (`completion.data`,
`cluttersearch completion make-data`). Not built yet: the network, its training, evaluation,
the shipped weights and the `completion` agent.
"""
