streams: [{id: "\n", uri: synthetic}]
