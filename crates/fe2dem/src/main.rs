fn main() {
    println!("fe2dem");
}
