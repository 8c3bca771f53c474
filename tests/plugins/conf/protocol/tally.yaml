name: tally
episodes: 4
flips: 10
