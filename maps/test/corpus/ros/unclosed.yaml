image: [
